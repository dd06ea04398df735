"""`harness serve-base` in a subprocess of this checkout's code, for the tests of the bases
that talk to a server (base=remote, base=openpi)."""

from __future__ import annotations

import os
import re
import select
import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SERVING = re.compile(r"serving base \w+ on ((?:http|ws)://127\.0\.0\.1:\d+)")


@contextmanager
def served_base(log_dir: Path, *settings: str) -> Iterator[str]:
    """`harness serve-base port=0 SETTINGS...` until the block ends; yields the URL its
    first line names (stderr in log_dir, quoted when it does not start)."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])]))
    log_path = log_dir / "stderr.log"
    with open(log_path, "w") as log:
        proc = subprocess.Popen([sys.executable, "-m", "harness", "serve-base", "port=0",
                                 *settings], cwd=ROOT, env=env, stdout=subprocess.PIPE,
                                stderr=log, text=True)
        try:
            ready, _, _ = select.select([proc.stdout], [], [], 60)
            line = proc.stdout.readline() if ready else ""
            match = SERVING.search(line)
            assert match, (f"the server did not start: {line!r}, exit code {proc.poll()}, "
                           f"stderr: {log_path.read_text()[-2000:]}")
            yield match.group(1)
        finally:
            proc.terminate()
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
