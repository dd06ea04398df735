"""Progress in a log: a line every few percent off a terminal, a bar on one."""

from __future__ import annotations

import io

from harness.runtime.records.progress import Progress, job_label, tracked


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_off_a_terminal_a_line_every_five_percent_with_the_detail():
    lines: list[str] = []
    p = Progress("evaluating x", 100, echo=lines.append, stream=io.StringIO(),
                 detail=lambda: "lift_can 7/100")
    for _ in range(100):
        p.update()
    p.close()
    assert lines[0] == "evaluating x: 100 ep to run"
    assert len(lines) == 1 + 20  # the announcement, then 5%, 10%, ... 100%
    assert lines[1].startswith("evaluating x: 5/100 ep (5%)") and "left" in lines[1]
    assert lines[-1].startswith("evaluating x: 100/100 ep (100%)") and "left" not in lines[-1]
    assert lines[-1].endswith("; lift_can 7/100")


def test_a_resumed_phase_counts_from_where_it_was_and_a_terminal_gets_a_bar(capsys):
    lines: list[str] = []
    p = Progress("evaluating x", 10, initial=6, echo=lines.append, stream=io.StringIO())
    assert lines == ["evaluating x: 4 ep to run (6 of 10 already done)"]
    p.update(4)
    assert lines[-1].startswith("evaluating x: 10/10 ep (100%)")

    term, lines = Terminal(), []
    p = Progress("evaluating x", 10, echo=lines.append, stream=term)
    p.update(3)
    p.write("a note")
    p.close()
    assert lines == [] and "3/10" in term.getvalue()
    assert "a note" in capsys.readouterr().out  # on stdout, with the other messages
    # bar=False (progress_bar=false) keeps the lines even on a terminal
    Progress("evaluating x", 10, echo=lines.append, stream=term, bar=False).update(10)
    assert lines[-1].startswith("evaluating x: 10/10")


def test_tracked_passes_items_through_and_labels_jobs_by_kind():
    lines: list[str] = []
    assert list(tracked(iter(range(3)), "training", 3, "jobs", echo=lines.append)) == [0, 1, 2]
    assert lines[-1].startswith("training: 3/3 jobs (100%)")

    from harness.runtime.execution.jobs import EpisodeJob

    assert job_label([EpisodeJob("lift_can", 0, 1), EpisodeJob("lift_can", 1, 2)]) == "episodes"
