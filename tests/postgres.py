"""A throwaway PostgreSQL server for the tests: Debian's binaries, a database cluster in a
temporary directory, listening on 127.0.0.1 and a free port, trust authentication for the
`postgres` role. PostgreSQL refuses to run as root (CI runs as root): then the server runs
as the `postgres` system user the Debian package makes, in a directory it owns."""

from __future__ import annotations

import glob
import os
import pwd
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

from tests.mlflow_server import free_port


def binaries() -> Path | None:
    """The newest installed PostgreSQL's bin directory (None: not installed)."""
    found = sorted(glob.glob("/usr/lib/postgresql/*/bin/initdb"),
                   key=lambda p: int(Path(p).parts[-3]))
    return Path(found[-1]).parent if found else None


@dataclass
class Postgres:
    root: Path
    port: int
    as_user: list[str]  # the command prefix that runs as the server's user

    @property
    def uri(self) -> str:
        return f"postgresql://postgres@127.0.0.1:{self.port}/mlflow"

    def stop(self) -> None:
        subprocess.run([*self.as_user, str(binaries() / "pg_ctl"), "-D",
                        str(self.root / "data"), "-m", "immediate", "stop"],
                       capture_output=True, timeout=60)
        shutil.rmtree(self.root, ignore_errors=True)


def start_postgres() -> Postgres:
    bin_dir = binaries()
    if bin_dir is None:
        raise FileNotFoundError("PostgreSQL is not installed (scripts/install-postgres.sh)")
    # not under pytest's tmp_path: its parents are closed to other users
    root = Path(tempfile.mkdtemp(prefix="harness-pg-"))
    as_user: list[str] = []
    if os.geteuid() == 0:
        user = pwd.getpwnam("postgres")
        os.chown(root, user.pw_uid, user.pw_gid)
        as_user = ["runuser", "-u", "postgres", "--"]
    port = free_port()
    run = lambda *cmd: subprocess.run([*as_user, *cmd], check=True, capture_output=True,  # noqa: E731
                                      text=True, timeout=120)
    run(str(bin_dir / "initdb"), "-D", str(root / "data"), "-U", "postgres",
        "--auth=trust", "--no-sync")
    run(str(bin_dir / "pg_ctl"), "-D", str(root / "data"), "-l", str(root / "server.log"),
        "-o", f"-h 127.0.0.1 -p {port} -k {root}", "-w", "start")
    run(str(bin_dir / "createdb"), "-h", "127.0.0.1", "-p", str(port), "-U", "postgres",
        "mlflow")
    return Postgres(root, port, as_user)
