"""Durable records, one JSON line each, so a killed run or trial session resumes without
re-running anything.

Each record is flushed and fsynced before the next result is taken. A kill can tear at most
the last line; reading ignores a torn last line (that record's work is simply done again)
and refuses corruption anywhere else. Records are dataclasses; each has a key (an episode's
(task, index), a trial's place in the session) that may appear once.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Hashable
from dataclasses import asdict
from pathlib import Path
from typing import Generic, TypeVar

from harness.kernel.types import EpisodeRecord

R = TypeVar("R")


class Journal(Generic[R]):
    def __init__(self, path: Path, decode: Callable[[dict], R] = EpisodeRecord.from_dict,
                 key: Callable[[R], Hashable] = lambda r: (r.task, r.index)) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._decode, self._key = decode, key
        self.records: dict[Hashable, R] = {}
        if self.path.exists():
            self._load()
        self._fh = open(self.path, "a", encoding="utf-8")  # noqa: SIM115 - kept open

    def _load(self) -> None:
        lines = self.path.read_text(encoding="utf-8").splitlines()
        good_bytes = 0
        for i, line in enumerate(lines):
            try:
                rec = self._decode(json.loads(line))
            except (json.JSONDecodeError, TypeError) as exc:
                if i == len(lines) - 1:
                    break  # torn by a kill mid-write: drop it, the work is done again
                raise ValueError(f"{self.path}:{i + 1} is corrupt: {exc}") from exc
            self.records[self._key(rec)] = rec
            good_bytes += len(line.encode("utf-8")) + 1
        with open(self.path, "r+b") as fh:  # cut a torn tail so appends start clean
            fh.truncate(good_bytes)

    def done(self, key: Hashable) -> bool:
        return key in self.records

    def append(self, record: R) -> None:
        key = self._key(record)
        if key in self.records:
            raise ValueError(f"record {key} is already in the journal")
        self._fh.write(json.dumps(asdict(record), sort_keys=True) + "\n")  # type: ignore[call-overload]
        self._fh.flush()
        os.fsync(self._fh.fileno())
        self.records[key] = record

    def where(self, keep: Callable[[R], bool]) -> list[R]:
        """The records `keep` accepts, in key order."""
        return [r for k, r in sorted(self.records.items()) if keep(r)]  # type: ignore[type-var]

    def for_task(self, task: str) -> list[R]:
        return self.where(lambda r: r.task == task)  # type: ignore[attr-defined]

    def close(self) -> None:
        self._fh.close()
