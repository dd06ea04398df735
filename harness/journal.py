"""Durable per-episode records, so a killed run resumes without re-running anything.

One JSON line per finished episode, flushed and fsynced before the next result is taken.
A kill can tear at most the last line; reading ignores a torn last line (that episode is
simply run again) and refuses corruption anywhere else.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from harness.types import EpisodeRecord


class Journal:
    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.records: dict[tuple[str, int], EpisodeRecord] = {}
        if self.path.exists():
            self._load()
        self._fh = open(self.path, "a", encoding="utf-8")  # noqa: SIM115 - kept open

    def _load(self) -> None:
        lines = self.path.read_text(encoding="utf-8").splitlines()
        good_bytes = 0
        for i, line in enumerate(lines):
            try:
                rec = EpisodeRecord.from_dict(json.loads(line))
            except (json.JSONDecodeError, TypeError) as exc:
                if i == len(lines) - 1:
                    break  # torn by a kill mid-write: drop it, the episode re-runs
                raise ValueError(f"{self.path}:{i + 1} is corrupt: {exc}") from exc
            self.records[(rec.task, rec.index)] = rec
            good_bytes += len(line.encode("utf-8")) + 1
        with open(self.path, "r+b") as fh:  # cut a torn tail so appends start clean
            fh.truncate(good_bytes)

    def done(self, task: str, index: int) -> bool:
        return (task, index) in self.records

    def append(self, record: EpisodeRecord) -> None:
        key = (record.task, record.index)
        if key in self.records:
            raise ValueError(f"episode {key} is already in the journal")
        self._fh.write(json.dumps(record.to_dict(), sort_keys=True) + "\n")
        self._fh.flush()
        os.fsync(self._fh.fileno())
        self.records[key] = record

    def for_task(self, task: str) -> list[EpisodeRecord]:
        return sorted((r for (t, _), r in self.records.items() if t == task),
                      key=lambda r: r.index)

    def close(self) -> None:
        self._fh.close()
