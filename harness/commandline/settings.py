"""What the commands configured by one dataclass share: where the runs and their MLflow
store are, a page to publish, an executor, and the checks every one of them makes. A
command's settings dataclass inherits the parts it has; its validate() adds its own checks
to theirs (`super().validate()`), each raising UsageError naming the bad value and what is
valid."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from harness.commandline.compose import UsageError
from harness.commandline.publish import publish


@dataclass
class CommandSettings:
    def validate(self) -> None:
        """Every value checked before anything runs or is written."""

    def check_int(self, key: str, at_least: int = 1, optional: bool = False,
                  hint: str = "") -> None:
        v = getattr(self, key)
        if optional and v is None:
            return
        if not isinstance(v, int) or isinstance(v, bool) or v < at_least:
            what = {0: "a non-negative integer", 1: "a positive integer"}.get(
                at_least, f"an integer >= {at_least}")
            raise UsageError(f"{key} must be {what}{' or null' if optional else ''}{hint}, "
                             f"got {v!r}")

    def check_choice(self, key: str, valid: Iterable[str]) -> None:
        valid = list(valid)
        if getattr(self, key) not in valid:
            raise UsageError(f"unknown {key} {getattr(self, key)!r}; valid: "
                             f"{', '.join(valid)}")


@dataclass
class StoreSettings(CommandSettings):
    output_dir: str = "runs"  # run folders and (by default) the SQLite MLflow store
    tracking_uri: str | None = None  # null: $MLFLOW_TRACKING_URI, else <output_dir>/mlflow.db

    def store_uri(self) -> str:
        from harness.runtime.records.tracking import resolve_tracking_uri

        return resolve_tracking_uri(self.tracking_uri, Path(self.output_dir))

    def log_report(self, experiment: str, name: str, metrics: dict[str, float],
                   artifacts: Iterable[Path | str], summary: Path) -> str:
        """The command's outcome as one finished MLflow run of `experiment`, with these
        settings as its params; returns its id."""
        from harness.runtime.records.tracking import Tracker

        tracker, run_id = Tracker.report_run(self.tracking_uri, self.output_dir, experiment,
                                             name, asdict(self))
        for path in artifacts:
            tracker.client.log_artifact(run_id, str(path))
        tracker.finish_parent(run_id, metrics, summary)
        return run_id


@dataclass
class PublishSettings(CommandSettings):
    publish: str | None = None  # a Markdown file to write the stamped table to (docs/results/)

    def publish_page(self, title: str, body: str, notes: str = "", echo: Any = print,
                     commit: str | None = None) -> Path | None:
        """Write the page if `publish` names one; say where."""
        if not self.publish:
            return None
        path = publish(self.publish, title, body, notes, commit)
        echo(f"published: {path}")
        return path


@dataclass
class ExecutorSettings(CommandSettings):
    executor: str = "processes"
    workers: int | None = None

    def validate(self) -> None:
        from harness.runtime.execution.executors import EXECUTORS

        super().validate()
        self.check_choice("executor", EXECUTORS)
        self.check_int("workers", optional=True)


@dataclass
class PairedTestSettings(CommandSettings):
    """The paired comparison's thresholds (analysis.paired_comparison)."""

    alpha: float = 0.05
    margin: float = 0.10

    def validate(self) -> None:
        super().validate()
        if not 0 < self.alpha < 1:
            raise UsageError(f"alpha must be in (0, 1), got {self.alpha!r}")
        if not 0 <= self.margin <= 1:
            raise UsageError(f"margin must be in [0, 1], got {self.margin!r}")
