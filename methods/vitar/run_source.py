"""A finished ViTaR run as the source of a diagnostic protocol (stability, multiscale):
its config, its simulator/base/realism as a worker, its branch groups and its models, all
read back from MLflow, so a protocol reruns nothing of the training."""

from __future__ import annotations

import json
from dataclasses import dataclass, replace
from pathlib import Path

from harness.commandline.compose import UsageError
from harness.pipeline.lookup import download, tracked_run
from harness.pipeline.plan import Plan, plan_run, settings_of
from harness.runtime.episode.branches import BranchGroup, GroupSpec, load_groups
from harness.runtime.execution.worker import WorkerSpec
from methods.vitar.settings import ViTaRConfig


@dataclass
class VitarSource:
    client: object
    run_id: str
    run_name: str
    tags: dict[str, str]
    config: dict  # the run's resolved config
    plan: Plan
    vitar: ViTaRConfig

    @staticmethod
    def find(ref: str, output_dir: str, tracking_uri: str | None, work: Path) -> "VitarSource":
        client, run = tracked_run(ref, output_dir, tracking_uri)
        tags = dict(run.data.tags)
        if tags.get("method") != "vitar":
            raise UsageError(f"run {run.info.run_name} is a {tags.get('method')!r} run; the "
                             f"protocol reads a vitar run's branch groups and models")
        if run.info.status != "FINISHED":
            raise UsageError(f"run {run.info.run_name} is {run.info.status}, not FINISHED")
        config = json.loads(download(client, run.info.run_id, "config.json",
                                     work / "config").read_text())
        return VitarSource(client, run.info.run_id, run.info.run_name, tags, config,
                           plan_run(config), ViTaRConfig.from_dict(settings_of(config["method"])))

    def worker(self) -> WorkerSpec:
        """The run's simulator, base, rollout and realism; no method (jobs bring theirs)."""
        return replace(self.plan.worker, method=None, method_config={})

    def tasks(self, wanted: list[str]) -> list[str]:
        """`wanted` ([] : all) among the run's tasks; a task the run has not is refused."""
        tasks = list(self.plan.tasks)
        bad = [t for t in wanted if t not in tasks]
        if bad:
            raise UsageError(f"task(s) {bad} are not in run {self.run_name}; valid: "
                             f"{', '.join(tasks)}")
        return list(wanted) or tasks

    def groups(self, task: str, work: Path) -> tuple[list[BranchGroup], dict]:
        folder = work / "groups" / "branch_groups"
        if not folder.is_dir():  # every task's file comes in one download
            folder = download(self.client, self.run_id, "branch_groups", work / "groups")
        files = sorted(folder.glob(f"branches_{task}_*.json"))
        if len(files) != 1:
            raise UsageError(f"run {self.run_name} has {len(files)} branch-group files for "
                             f"task {task} (expected one)")
        return load_groups(files[0])

    def model(self, task: str, work: Path) -> Path:
        return download(self.client, self.run_id, f"models/{task}.pt", work / "models")

    def spec(self, task: str, index: int, seed: int, residuals) -> GroupSpec:
        """A rollout's group spec with the run's collection settings."""
        b = self.vitar.branches
        return GroupSpec(task, index, seed, tuple(map(tuple, residuals)), b.intervention_chunks,
                         b.continuation_chunks, b.max_chunks, b.decisions_per_episode,
                         b.decision_rule)

    def store(self) -> tuple[str, Path]:
        """(tracking URI, folder) of the run's store, where a protocol logs its own run (a
        SQLite store's artifacts live beside its database)."""
        uri = self.client.tracking_uri
        folder = Path(uri.removeprefix("sqlite:///")).parent if uri.startswith("sqlite:///") \
            else Path(".")
        return uri, folder

    def record(self, kind: str, result: dict, text: str, title: str, config: dict,
               metrics: dict[str, float], publish_to: str | None, log: bool, work: Path,
               echo) -> Path:
        """A protocol's outcome: `<kind>.json` and `<kind>.md`, the published table, and an
        MLflow run in experiment `kind` (tagged with this source run) holding them."""
        from harness.commandline.publish import publish
        from harness.runtime.records.tracking import Tracker

        echo(text)
        out = work / kind
        out.mkdir()
        (out / f"{kind}.json").write_text(json.dumps(result, indent=1, sort_keys=True))
        md = publish(out / f"{kind}.md", title, text)
        if publish_to:
            publish(publish_to, title, text)
        if log:
            tracker, rid = Tracker.report_run(*self.store(), kind, f"{kind}__{self.run_name}",
                                              config, self.describe())
            tracker.log_metrics(rid, metrics)
            tracker.log_path(rid, out)
            tracker.client.set_terminated(rid, "FINISHED")
            echo(f"{kind}: logged to MLflow run {rid} (experiment {kind})")
        return Path(publish_to) if publish_to else md

    def describe(self) -> dict[str, str]:
        """Tags for a protocol's MLflow run: what it was measured on."""
        keys = ("suite", "sim", "base", "realism", "seed", "variant", "protocol")
        return {**{k: self.tags[k] for k in keys if k in self.tags},
                "source_run": self.run_name, "source_run_id": self.run_id}
