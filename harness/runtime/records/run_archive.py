"""A finished run kept in git, and put back on another machine.

A benchmark takes more hours than a machine may live; the repository outlives both. An
archived run is a folder small enough to commit:

    <run name>/folder/...       the run folder, without what is made again or is too big
                                for git (LEFT_OUT_OF_FOLDER; model files unless kept)
    <run name>/mlflow.json      its MLflow runs: the run, its children, its matched reference
                                and that one's children, each with its experiment, name,
                                status, times, params, tags, every metric's history, its
                                dataset inputs, the artifacts kept and those left out
    <run name>/artifacts/<n>/   the kept artifacts of the n-th of those runs (a file the
                                folder holds already is named there, not stored twice)

`restore_run` puts one back: new MLflow runs in the target store (the same experiment
names), every old id and the old output folder replaced by the new ones in the folder's
JSON, the params, the tags and the JSON artifacts; then the folder goes into place, last,
so a run whose folder is there is whole. A restore that was cut short left runs tagged
with their old id and no folder: they are deleted and the run restored again.

Left out, and why: videos (a replay of the journal's episode makes them again), kept
training jobs (only a killed run needs them), demonstrations (the expert makes them again
from the training seeds), MLflow-format model directories and their registry versions (a
second copy of the run's own model file), and model files unless `keep_models` (a model
only a later run or page reads is worth its megabytes).
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

ARCHIVE_FORMAT = 1
RECORDS = "mlflow.json"
ARCHIVED_ID = "harness.archived_id"  # tag of a restored MLflow run: its id in the old store
LEFT_OUT_OF_FOLDER = ("videos", "train/jobs", "train/mlflow", "mlflow_outbox")
LEFT_OUT_ARTIFACTS = ("videos", "datasets")
MODEL_FILES = (".pt", ".zip")  # a learned method's model file per task (torch; SB3)
BATCH = {"metrics": 1000, "params": 100, "tags": 100}  # MLflow's log_batch limits


@dataclass(frozen=True)
class ArchivedRun:
    name: str
    runs: int  # MLflow runs
    files: int  # files stored
    bytes: int
    left_out: list[str]  # what was not kept (paths, relative to the folder or artifacts)


# ---------------------------------------------------------------------- export
def machine_facts() -> dict[str, Any]:
    """The machine the archive is written on (a run is archived minutes after it ends, on
    its own machine): two machines of one CPU name here differ 2x in speed, so a wall time
    means something only beside the machine it was measured on."""
    facts: dict[str, Any] = {}
    try:
        facts["machine_id"] = Path("/etc/machine-id").read_text().strip()
    except OSError:
        pass
    try:
        info = Path("/proc/cpuinfo").read_text().split("\n\n")[0]
    except OSError:
        return facts
    fields = dict(line.split(":", 1) for line in info.splitlines() if ":" in line)
    fields = {k.strip(): v.strip() for k, v in fields.items()}
    facts.update({"cpu": fields.get("model name"), "cpu_family": fields.get("cpu family"),
                  "cpu_model": fields.get("model"), "bogomips": fields.get("bogomips"),
                  "avx512": "avx512f" in fields.get("flags", "").split(),
                  "cores": os.cpu_count()})
    return facts


def mlflow_family(client, parent_id: str) -> list[Any]:
    """The run, its children, its matched reference cohort and that one's children: every
    MLflow run a finished `harness run` made, parents before their children."""
    parent = client.get_run(parent_id)
    exp = parent.info.experiment_id
    out = [parent, *_children(client, exp, parent_id)]
    matched = parent.data.tags.get("matched_reference_run")
    if matched:
        out += [client.get_run(matched), *_children(client, exp, matched)]
    return out


def _children(client, experiment_id: str, parent_id: str) -> list[Any]:
    runs = client.search_runs([experiment_id],
                              filter_string=f"tags.mlflow.parentRunId = '{parent_id}'",
                              max_results=1000)
    return sorted(runs, key=lambda r: (r.info.run_name or "", r.info.run_id))


def _left_out_of_folder(rel: Path, keep_models: bool) -> bool:
    text = rel.as_posix()
    if any(text == p or text.startswith(p + "/") for p in LEFT_OUT_OF_FOLDER):
        return True
    return (not keep_models and rel.parts[0] == "train" and rel.suffix in MODEL_FILES)


def _sha(path: Path) -> str:
    digest = hashlib.sha256()
    with path.open("rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _artifact_files(client, run_id: str, path: str | None = None
                    ) -> tuple[list[str], list[str]]:
    """(the run's artifact files, the MLflow model directories among its artifacts)."""
    files, model_dirs = [], []
    for info in client.list_artifacts(run_id, path):
        if not info.is_dir:
            files.append(info.path)
            continue
        inner = client.list_artifacts(run_id, info.path)
        if any(Path(i.path).name == "MLmodel" for i in inner):
            model_dirs.append(info.path)
            continue
        more, dirs = _artifact_files(client, run_id, info.path)
        files += more
        model_dirs += dirs
    return files, model_dirs


def _metric_histories(client, run) -> dict[str, list[list[Any]]]:
    return {key: [[m.value, m.timestamp, m.step]
                  for m in client.get_metric_history(run.info.run_id, key)]
            for key in sorted(run.data.metrics)}


def _inputs(run) -> list[dict[str, Any]]:
    inputs = getattr(run, "inputs", None)
    out = []
    for di in (getattr(inputs, "dataset_inputs", None) or []):
        d = di.dataset
        out.append({"name": d.name, "digest": d.digest, "source_type": d.source_type,
                    "source": d.source, "schema": d.schema, "profile": d.profile,
                    "tags": {t.key: t.value for t in di.tags}})
    return out


def export_run(client, folder: Path, dest: Path, keep_models: bool = False) -> ArchivedRun:
    """Archive the finished run in `folder` (its MLflow runs read through `client`) as
    `dest`, written beside it and moved into place whole."""
    os.environ.setdefault("MLFLOW_ENABLE_ARTIFACTS_PROGRESS_BAR", "false")  # a log, not a tty
    folder = Path(folder)
    state = json.loads((folder / "run.json").read_text())
    if state.get("status") != "finished" or not (folder / "summary.json").is_file():
        raise ValueError(f"run {folder.name} is not finished: only a finished run is archived")
    parent = state.get("parent_run_id") or ""
    if not parent or parent.startswith("offline-"):
        raise ValueError(f"run {folder.name} has MLflow writes waiting in its outbox: send "
                         f"them first (harness sync {folder.name})")
    tmp = dest.with_name(dest.name + ".partial")
    shutil.rmtree(tmp, ignore_errors=True)
    left_out: list[str] = []
    by_hash: dict[str, str] = {}
    files = size = 0
    for path in sorted(p for p in folder.rglob("*") if p.is_file()):
        rel = path.relative_to(folder)
        if _left_out_of_folder(rel, keep_models):
            left_out.append(f"folder/{rel.as_posix()}")
            continue
        target = tmp / "folder" / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(path, target)
        files, size = files + 1, size + path.stat().st_size
        if path.stat().st_size > 1 << 16:
            by_hash[_sha(path)] = f"folder/{rel.as_posix()}"
    records = []
    for n, run in enumerate(mlflow_family(client, parent)):
        rid = run.info.run_id
        artifact_files, model_dirs = _artifact_files(client, rid)
        left_out += [f"artifacts/{n}/{d}/ (an MLflow-format model)" for d in model_dirs]
        kept: list[dict[str, str]] = []
        for art in artifact_files:
            top = art.split("/")[0]
            is_model = top == "models" and Path(art).suffix in MODEL_FILES
            if top in LEFT_OUT_ARTIFACTS or (is_model and not keep_models):
                left_out.append(f"artifacts/{n}/{art}")
                continue
            where = tmp / "artifacts" / str(n)
            local = Path(client.download_artifacts(rid, art, str(where / "_download")))
            digest = _sha(local) if local.stat().st_size > 1 << 16 else None
            if digest in by_hash:
                kept.append({"path": art, "same_as": by_hash[digest]})
                local.unlink()
                continue
            target = where / art
            target.parent.mkdir(parents=True, exist_ok=True)
            local.replace(target)
            kept.append({"path": art})
            files, size = files + 1, size + target.stat().st_size
        shutil.rmtree(tmp / "artifacts" / str(n) / "_download", ignore_errors=True)
        versions = client.search_model_versions(f"run_id = '{rid}'")
        records.append({
            "id": rid,
            "experiment": client.get_experiment(run.info.experiment_id).name,
            "name": run.info.run_name, "status": run.info.status,
            "start_time": run.info.start_time, "end_time": run.info.end_time,
            "params": dict(run.data.params), "tags": dict(run.data.tags),
            "metrics": _metric_histories(client, run), "inputs": _inputs(run),
            "artifacts": kept,
            "registered_versions_not_kept": [f"{v.name}/{v.version}" for v in versions]})
    meta = {"format": ARCHIVE_FORMAT, "run": folder.name,
            "output_dir": state["config"].get("output_dir"),
            "tracking_uri": client.tracking_uri, "models_kept": keep_models,
            "archived_on": machine_facts(),
            "left_out": left_out, "runs": records}
    (tmp / RECORDS).write_text(json.dumps(meta, indent=1, sort_keys=True))
    shutil.rmtree(dest, ignore_errors=True)
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp.replace(dest)
    return ArchivedRun(folder.name, len(records), files, size, left_out)


# ---------------------------------------------------------------------- restore
def _rewriter(pairs: dict[str, str]):
    """A function replacing every old string of `pairs` by its new one, in any text."""
    ordered = sorted(pairs.items(), key=lambda kv: -len(kv[0]))  # the longest first

    def rewrite(text: str) -> str:
        for old, new in ordered:
            if old and old != new:
                text = text.replace(old, new)
        return text

    return rewrite


def _rewrite_json_files(root: Path, rewrite) -> None:
    for path in root.rglob("*.json"):
        text = path.read_text()
        new = rewrite(text)
        if new != text:
            path.write_text(new)


def _discard_cut_short(client, old_ids: list[str]) -> None:
    """Delete the runs an interrupted restore of these old ids left in the store."""
    experiments = [e.experiment_id for e in client.search_experiments()]
    for old in old_ids:
        for run in client.search_runs(experiments,
                                      filter_string=f"tags.`{ARCHIVED_ID}` = '{old}'"):
            client.delete_run(run.info.run_id)


def _batches(items: list, size: int):
    for i in range(0, len(items), size):
        yield items[i:i + size]


def restore_run(tracker, archived: Path, output_dir: Path) -> Path:
    """Put the archived run back: its MLflow runs into `tracker`'s store, its folder into
    `output_dir` (returned). A run whose folder is there already is left as it is."""
    from mlflow.entities import Dataset, DatasetInput, InputTag, Metric, Param, RunTag

    meta = json.loads((archived / RECORDS).read_text())
    if meta.get("format") != ARCHIVE_FORMAT:
        raise ValueError(f"{archived}: archive format {meta.get('format')!r}, this harness "
                         f"reads format {ARCHIVE_FORMAT}")
    output_dir = Path(output_dir)
    final = output_dir / meta["run"]
    if (final / "run.json").exists():
        return final
    client = tracker.client
    _discard_cut_short(client, [r["id"] for r in meta["runs"]])
    ids: dict[str, str] = {}
    for rec in meta["runs"]:  # parents first: a child's tag names its new parent
        tags = {ARCHIVED_ID: rec["id"]}
        parent = rec["tags"].get("mlflow.parentRunId")
        if parent:
            tags["mlflow.parentRunId"] = ids.get(parent, parent)
        run = client.create_run(tracker.experiment(rec["experiment"]),
                                start_time=rec["start_time"], tags=tags, run_name=rec["name"])
        ids[rec["id"]] = run.info.run_id
    pairs = {**ids, meta["tracking_uri"]: tracker.uri}
    old_out = meta.get("output_dir") or ""
    if Path(old_out).is_absolute():  # a relative one ("runs") is no path to look for
        pairs[old_out] = str(output_dir.resolve())
    rewrite = _rewriter(pairs)
    tmp = output_dir / f".{meta['run']}.restoring"
    shutil.rmtree(tmp, ignore_errors=True)
    shutil.copytree(archived / "folder", tmp)
    _rewrite_json_files(tmp, rewrite)
    for n, rec in enumerate(meta["runs"]):
        rid = ids[rec["id"]]
        skip = {"mlflow.runName", "mlflow.parentRunId"}
        tags = [RunTag(k, rewrite(v)) for k, v in rec["tags"].items() if k not in skip]
        params = [Param(k, rewrite(v)) for k, v in rec["params"].items()]
        metrics = [Metric(key, value, ts, step) for key, history in rec["metrics"].items()
                   for value, ts, step in history]
        for kind, items in (("tags", tags), ("params", params), ("metrics", metrics)):
            for part in _batches(items, BATCH[kind]):
                client.log_batch(rid, **{kind: part})
        for d in rec["inputs"]:
            client.log_inputs(rid, [DatasetInput(
                Dataset(d["name"], d["digest"], d["source_type"], rewrite(d["source"]),
                        d["schema"], d["profile"]),
                [InputTag(k, v) for k, v in d["tags"].items()])])
        stored = archived / "artifacts" / str(n)
        for art in rec["artifacts"]:
            src = (archived / art["same_as"]) if "same_as" in art else stored / art["path"]
            staged = tmp.parent / f".{meta['run']}.artifact" / Path(art["path"]).name
            staged.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, staged)
            if staged.suffix == ".json":
                staged.write_text(rewrite(staged.read_text()))
            where = str(Path(art["path"]).parent)
            client.log_artifact(rid, str(staged), None if where == "." else where)
            shutil.rmtree(staged.parent)
        client.set_terminated(rid, rec["status"], end_time=rec["end_time"])
    tmp.replace(final)
    return final
