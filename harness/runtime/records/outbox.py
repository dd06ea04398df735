"""MLflow writes that survive a tracking server that is down: the run goes on, and what
could not be sent waits in the run folder (`mlflow_outbox/`) for `harness sync <run>`.

`OutboxClient` stands where the MLflow client stands in the Tracker. While the server
answers, every call goes straight through. The first call that fails to reach it (a
connection error, a timeout) switches the client to offline for the rest of the session:
that call and every later write is appended to the outbox instead. A run created offline
gets a placeholder id (`offline-<n>`), which later calls use like a real one; the files an
artifact call names are copied into the outbox, since temporary files are gone by sync
time. Reads return nothing offline (there is nothing in the server to find).

`sync_outbox` replays the outbox in order against the server, replacing placeholders with
the ids the server gives. It records each operation it has sent, so a sync that is
interrupted and run again sends nothing twice; a run it creates is tagged with its
placeholder, so a run created by an interrupted sync is found again, not made twice.
"""

from __future__ import annotations

import copy
import os
import pickle
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

OUTBOX = "mlflow_outbox"  # a run folder's outbox
OFFLINE_TAG = "harness.offline_id"
WRITES = {"create_run", "create_experiment", "log_batch", "log_artifact", "log_artifacts",
          "set_terminated", "set_tag", "log_inputs", "delete_run"}
READS = {"get_experiment_by_name": None, "search_runs": [], "get_run": None}


def unreachable(exc: BaseException) -> bool:
    """Is this the server not answering (not a bad request)?"""
    text = f"{type(exc).__name__}: {exc}"
    return any(s in text for s in ("Connection", "connection", "Max retries", "timed out",
                                   "Timeout", "refused", "API request to", "ConnectTimeout"))


@dataclass
class _RunInfo:
    run_id: str


@dataclass
class _Run:
    info: _RunInfo


class OutboxClient:
    def __init__(self, client, outbox: Path) -> None:
        self._client, self.outbox = client, Path(outbox)
        self.offline = False
        self.tracking_uri = client.tracking_uri
        self._count: int | None = None  # operations in the outbox, counted once

    # ------------------------------------------------------------------ offline state
    def pending(self) -> int:
        """Operations waiting in the outbox."""
        return pending(self.outbox)

    def _next(self) -> int:
        """The next operation's number (a resumed run's outbox already holds some)."""
        if self._count is None:
            self.outbox.mkdir(parents=True, exist_ok=True)
            self._count = len(list(self.outbox.glob("*.op")))
        self._count += 1
        return self._count - 1

    def _queue(self, op: str, args: tuple, kwargs: dict) -> Any:
        n = self._next()
        if op in ("log_artifact", "log_artifacts"):  # copy what the call names, now
            src = Path(args[1])
            dst = self.outbox / "files" / f"{n:06d}" / src.name
            dst.parent.mkdir(parents=True, exist_ok=True)
            (shutil.copytree if src.is_dir() else shutil.copy2)(src, dst)
            args = (args[0], str(dst), *args[2:])
        result = None
        if op == "create_run":
            result = _Run(_RunInfo(f"offline-{n}"))
        elif op == "create_experiment":
            result = f"offline-experiment-{args[0] if args else kwargs['name']}"
        path = self.outbox / f"{n:06d}.op"
        tmp = path.with_suffix(".tmp")
        tmp.write_bytes(pickle.dumps((op, args, kwargs, result)))
        os.replace(tmp, path)
        return result

    # ------------------------------------------------------------------ the client
    def __getattr__(self, name: str):
        target = getattr(self._client, name)
        if name not in WRITES and name not in READS:
            return target

        def call(*args, **kwargs):
            if self.offline:
                return self._offline(name, args, kwargs)
            try:
                return target(*args, **kwargs)
            except Exception as exc:
                if not unreachable(exc):
                    raise
                self.offline = True
                return self._offline(name, args, kwargs)

        return call

    def _offline(self, name: str, args: tuple, kwargs: dict) -> Any:
        if name in READS:  # nothing to find: an experiment is created later, say
            return copy.copy(READS[name])
        return self._queue(name, args, kwargs)


def _unsent(outbox: Path) -> list[Path]:
    sent = _sent(outbox)
    return [p for p in sorted(Path(outbox).glob("*.op")) if p.stem not in sent]


def _sent(outbox: Path) -> set[str]:
    log = Path(outbox) / "sent.txt"
    return set(log.read_text().split()) if log.exists() else set()


def sync_outbox(client, outbox: Path) -> dict[str, str]:
    """Send the outbox's operations; return placeholder -> real id for the runs and
    experiments it made (also kept in the outbox, for a later sync)."""
    outbox = Path(outbox)
    ids_file = outbox / "ids.pkl"
    ids: dict[str, str] = pickle.loads(ids_file.read_bytes()) if ids_file.exists() else {}

    def real(v: Any) -> Any:
        if isinstance(v, str) and v in ids:
            return ids[v]
        if isinstance(v, str) and v.startswith("offline-"):
            raise RuntimeError(f"outbox refers to {v}, which no earlier operation made")
        return v

    for path in _unsent(outbox):
        op, args, kwargs, placeholder = pickle.loads(path.read_bytes())
        args = tuple(real(a) for a in args)
        kwargs = {k: real(v) for k, v in kwargs.items()}
        if op == "create_experiment":
            name = args[0] if args else kwargs["name"]
            exp = client.get_experiment_by_name(name)
            ids[placeholder] = exp.experiment_id if exp else client.create_experiment(
                *args, **kwargs)
        elif op == "create_run":
            pid = placeholder.info.run_id
            exp_id = args[0] if args else kwargs["experiment_id"]
            found = client.search_runs([exp_id], filter_string=f"tags.`{OFFLINE_TAG}` = '{pid}'")
            if found:
                ids[pid] = found[0].info.run_id
            else:
                tags = {**(kwargs.pop("tags", None) or {}), OFFLINE_TAG: pid}
                ids[pid] = client.create_run(*args, tags=tags, **kwargs).info.run_id
        else:
            getattr(client, op)(*args, **kwargs)
        tmp = ids_file.with_suffix(".tmp")
        tmp.write_bytes(pickle.dumps(ids))
        os.replace(tmp, ids_file)
        with open(outbox / "sent.txt", "a") as fh:
            fh.write(path.stem + "\n")
    return ids


def pending(outbox: Path) -> int:
    """Operations in `outbox` not yet sent (0 when there is none)."""
    return len(_unsent(outbox)) if Path(outbox).is_dir() else 0
