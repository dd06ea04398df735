import json

import pytest

from harness.kernel.types import EpisodeRecord
from harness.runtime.records.journal import Journal


def _rec(task, i):
    return EpisodeRecord(task, i, 1_000_000 + i, i % 2 == 0, False, "horizon", 5, 0.3, 0.01)


def test_records_survive_reopening(tmp_path):
    j = Journal(tmp_path / "j.jsonl")
    for i in range(3):
        j.append(_rec("a", i))
    j.close()
    j2 = Journal(tmp_path / "j.jsonl")
    assert [r.index for r in j2.for_task("a")] == [0, 1, 2]
    assert j2.done(("a", 2)) and not j2.done(("a", 3))


def test_a_torn_last_line_is_dropped_and_appends_continue_cleanly(tmp_path):
    path = tmp_path / "j.jsonl"
    j = Journal(path)
    j.append(_rec("a", 0))
    j.close()
    with open(path, "a") as fh:
        fh.write('{"task": "a", "index": 1, "se')  # what a SIGKILL mid-write leaves
    j2 = Journal(path)
    assert not j2.done(("a", 1))
    j2.append(_rec("a", 1))
    j2.close()
    lines = path.read_text().splitlines()
    assert len(lines) == 2 and all(json.loads(x) for x in lines)


def test_corruption_before_the_last_line_is_refused(tmp_path):
    path = tmp_path / "j.jsonl"
    path.write_text("not json\n" + json.dumps(_rec("a", 0).to_dict()) + "\n")
    with pytest.raises(ValueError, match="corrupt"):
        Journal(path)


def test_duplicates_are_refused(tmp_path):
    j = Journal(tmp_path / "j.jsonl")
    j.append(_rec("a", 0))
    with pytest.raises(ValueError, match="already"):
        j.append(_rec("a", 0))
