"""`harness ablations`: ViTaR's ablations of the paper, each its own tracked run.

Every ablation is a set of config overrides of `method=vitar` (methods/vitar/settings.py),
run through the normal `harness run` path with its name as the `variant` tag, on the same
evaluation starts; then one table in the paper's shape (success per task, mean, paired
difference against the reference, Rec / Pres / Unsafe).

    harness ablations                                  # all of them, default sim
    harness ablations names=[full,wo_tac,option_random] sim=maniskill episodes=50
    harness ablations publish=docs/results/ablations.md    # ... and the table, stamped
    harness ablations from=runs/ablations.json publish=...  # the tables again, no re-run

Below the table: the paper's ablation orderings checked on this port
(analysis/ablation_orderings.py), each variant against the full method on the same
evaluation starts.
"""

from __future__ import annotations

import json
from pathlib import Path

import yaml

from analysis.ablation_orderings import ordering_report
from harness.commandline.command import Command
from harness.commandline.compose import UsageError, compose
from harness.commandline.publish import publish
from harness.kernel.types import EpisodeRecord
from harness.pipeline.phases import Run
from harness.runtime.records.journal import Journal

ABLATIONS: dict[str, list[str]] = {
    "full": [],
    # contact / scale
    "wo_state": ["method.use_m=false"],
    "wo_tac": ["method.use_z=false"],
    "wo_both": ["method.use_m=false", "method.use_z=false"],
    "fixed_scale": ["method.fixed_scale=1.0"],
    # EGM (full = restore)
    "egm_raw_score": ["method.egm_loss=raw_score"],
    "egm_pair_rank": ["method.egm_loss=pair_rank"],
    "egm_gap": ["method.egm_loss=gap"],
    # RAM (full = full)
    "ram_egm_greedy": ["method.ram=egm_greedy"],
    "ram_outcome_only": ["method.ram=outcome_only"],
    "ram_effect_only": ["method.ram=effect_only"],
    "ram_unweighted": ["method.ram=unweighted"],
    "ram_two_stage": ["method.ram=two_stage"],
    # restoration treatment (full = downweight)
    "restore_strict_pass": ["method.restoration=strict_pass"],
    "restore_none": ["method.restoration=none"],
    "restore_relaxed": ["method.restoration=relaxed"],
    # option set
    "option_random": ["method.option_set=random"],
}


def parse(overrides: list[str]) -> tuple[list[str], list[str], str | None]:
    """(ablation names, the remaining `harness run` overrides, where to publish the table);
    unknown names refused."""
    names, rest, doc = list(ABLATIONS), [], None
    for ov in overrides:
        key, _, value = ov.partition("=")
        if key == "names":
            names = yaml.safe_load(value)
            if not isinstance(names, list):
                names = [names]
            bad = [n for n in names if n not in ABLATIONS]
            if bad:
                raise UsageError(f"unknown ablation(s) {bad}; valid: {', '.join(ABLATIONS)}")
        elif key == "publish":
            doc = value
        elif key in ("method", "variant", "run_name", "resume"):
            raise UsageError(f"{ov!r} is set by each ablation; give sim, tasks, episodes, "
                             f"seed, output_dir, executor... instead")
        else:
            rest.append(ov)
    return names, rest, doc


def run_ablations(overrides: list[str], echo=print) -> Path:
    source = next((ov.partition("=")[2] for ov in overrides if ov.startswith("from=")), None)
    if source is not None:
        return tables_again(Path(source), overrides, echo)
    names, rest, doc = parse(overrides)
    configs = {n: compose(["method=vitar", f"variant={n}", *ABLATIONS[n], *rest])
               for n in names}  # every config checked before the first run starts
    rows = {}
    for name, cfg in configs.items():
        echo(f"== ablation {name}: {' '.join(ABLATIONS[name]) or '(the full method)'}")
        rows[name] = json.loads(Run(cfg, echo).execute().read_text())
    out = Path(next(iter(configs.values()))["output_dir"]) / "ablations.json"
    out.write_text(json.dumps(rows, indent=2, sort_keys=True))
    return write_tables(out, rows, doc, echo)


def tables_again(source: Path, overrides: list[str], echo=print) -> Path:
    """The tables of finished ablations, from their ablations.json and run journals."""
    extra = [ov for ov in overrides if not ov.startswith(("from=", "publish="))]
    if extra:
        raise UsageError(f"from= takes only publish= beside it, got {extra}")
    if not source.is_file():
        raise UsageError(f"from={source}: no such file (an ablations.json that "
                         f"`harness ablations` wrote)")
    doc = next((ov.partition("=")[2] for ov in overrides if ov.startswith("publish=")), None)
    saved = json.loads(source.read_text())  # keys sorted: back to the ablations' order
    rows = {name: saved[name] for name in ABLATIONS if name in saved}
    runs = ", ".join(f"`{s['run_name']}`" for s in rows.values())
    return write_tables(source, rows, doc, echo,
                        notes=f"Regenerated from the finished runs in `{source.parent}`: {runs}.")


def write_tables(out: Path, rows: dict[str, dict], doc: str | None, echo=print,
                 notes: str = "") -> Path:
    table = format_table(rows)
    if "full" in rows:
        episodes = {name: _episodes(out.parent / s["run_name"]) for name, s in rows.items()}
        means = {name: s["mean_success_rate"] for name, s in rows.items()}
        table += ("\n\n## The paper's orderings on this port\n\n"
                  + ordering_report(means, episodes))
    out.with_suffix(".md").write_text(table + "\n")
    echo(table)
    echo(f"ablations: {out}")
    if doc:
        echo(f"published: {publish(doc, 'ViTaR ablations', table, notes)}")
    return out


def _episodes(run_dir: Path) -> list[EpisodeRecord]:
    path = run_dir / "journal.jsonl"
    if not path.is_file():  # a Journal would start an empty one: say which run is missing
        raise UsageError(f"{path}: no journal of the ablation run {run_dir.name!r} beside "
                         f"its ablations.json")
    journal = Journal(path)
    try:
        return journal.where(lambda r: True)
    finally:
        journal.close()


def format_table(rows: dict[str, dict]) -> str:
    tasks = list(next(iter(rows.values()))["tasks"])
    head = "| variant | " + " | ".join(tasks) + " | mean | paired diff | Rec | Pres | Unsafe |"
    lines = [head, "|" + "---|" * (len(tasks) + 6)]
    for name, s in rows.items():
        cells = [f"{s['tasks'][t]['successes']}/{s['tasks'][t]['episodes']}" for t in tasks]
        paired = [_task_mean(s.get("matched", {}), tasks, k)
                  for k in ("paired_difference", "rec", "pres", "unsafe")]
        lines.append(f"| {name} | " + " | ".join(cells) +
                     f" | {s['mean_success_rate']:.3f} | " + " | ".join(paired) + " |")
    return "\n".join(lines)


def _task_mean(matched: dict, tasks: list[str], key: str) -> str:
    vals = [matched[t][key] for t in tasks if t in matched and matched[t][key] is not None]
    return f"{sum(vals) / len(vals):.2f}" if vals else "-"


COMMAND = Command("ViTaR's ablations, each a tracked run, and their table\n"
                  "(names=[full,wo_tac,...] plus any `run` override; from=<ablations.json>)",
                  run_ablations)
