r"""The whole set of baselines on a suite, one run after the other, with each phase's wall time.
One command, prints the figures:

    python -m benchmarks.baselines output_dir=/tmp/set                 # univtac, pybullet
    python -m benchmarks.baselines output_dir=/tmp/ms sim=maniskill tasks=[lift_can] episodes=10
    python -m benchmarks.baselines output_dir=/tmp/set --with RUN_DIR ... \
        --publish docs/results/baselines.md

Every KEY=VALUE is a `harness run` override given to every run; `--methods` lists the runs,
each a set of overrides (default: ACT, ACT + tactile, the Tactile-VLA-style policy,
PPO-option, SAC-residual). The runs share output_dir, so the demonstrations are recorded
once and the frozen reference's matched episodes are run once. `--with` adds finished runs
(e.g. the reference and ViTaR) to the published table without re-running them; with
`--methods` given no runs, the page is made from `--with` runs alone.
"""

from __future__ import annotations

import argparse
import copy
import json
import time
from pathlib import Path

from analysis.paired_comparison import compare_records
from analysis.paper import PAPER_ROWS, PHYSICAL_MEANS
from analysis.tables import format_methods_table, format_oracle_table, run_label
from harness.commandline.compose import compose
from harness.commandline.publish import publish
from harness.pipeline.lookup import load_run
from harness.pipeline.phases import run
from harness.pipeline.plan import plan_run

BASELINES = ("method=act", "method=act method.tactile=true", "method=tactile_vla",
             "method=ppo_option", "method=sac_residual")
PHASES = ("collection_s", "training_s", "evaluation_s", "matched_reference_s")


REPORTED = {"univtac": "Rows marked (paper, not run here) are the paper's Table 1. ",
            "physical": "Rows marked (paper, not run here) are from the paper's physical-robot "
                        "figure; its averages: " + ", ".join(
                            f"{k} {v:.3f}" for k, v in PHYSICAL_MEANS.items()) + ". "}


def paper_columns(suite: str, summaries: list[dict]
                  ) -> tuple[tuple[str, ...] | None, dict[str, tuple[float, ...]]]:
    """The suite's task order and the paper's rows, both cut to the tasks that were run
    (a smaller protocol's runs and the paper's figures are then averaged alike)."""
    paper, order = PAPER_ROWS.get(suite, ({}, None))
    if order is None:
        return None, {}
    ran = {t for s in summaries for t in s["tasks"]}
    keep = [i for i, t in enumerate(order) if t in ran]
    return (tuple(order[i] for i in keep),
            {name: tuple(values[i] for i in keep) for name, values in paper.items()})


def methods_page(summaries: list[dict], notes: str = "", overrides: str = ""
                 ) -> tuple[str, str, str]:
    """(title, table, notes) of a methods page: the runs side by side with the paper's rows
    for their suite, and a sentence naming the simulators, the overrides and the runs."""
    suite = summaries[0]["suite"]
    order, paper = paper_columns(suite, summaries)
    table = format_methods_table(summaries, paper, order)
    sims = sorted({s["sim"] for s in summaries})
    given = f"overrides `{overrides}`; " if overrides else ""
    text = (f"Simulator(s): {', '.join(sims)}; {given}runs: "
            + ", ".join(f"`{s['run_name']}`" for s in summaries) + ". "
            + REPORTED.get(suite, "")
            + "Train s is collection (demonstrations, base runs) plus training. " + notes)
    return f"Methods on {suite}", table, text


def paired_table(runs: list[tuple[dict, Path]]) -> str:
    """Each run against the reference and against ViTaR (its default run), episode by
    episode on the same starts, pooled over the tasks: the difference in success rate
    with its 95% Newcombe interval. Empty without a reference or a ViTaR run."""
    by_label = {run_label(s): folder for s, folder in runs}
    # the anchors: the base alone (the reference row, over whatever base) and ViTaR
    anchors = [next((n for n in by_label if n.split(" over ")[0] == a), None)
               for a in ("reference", "vitar")]
    anchors = [a for a in anchors if a is not None]
    if not anchors:
        return ""
    records = {name: load_run(str(folder), str(folder.parent)).records
               for name, folder in by_label.items()}
    rows = ["| method | " + " | ".join(f"it - {a}" if a.startswith("reference") else
                                       f"{a} - it" for a in anchors) + " |",
            "|---" * (len(anchors) + 1) + "|"]
    for name in by_label:
        cells = []
        for anchor in anchors:
            if name == anchor:
                cells.append("")
                continue
            a, b = ((records[anchor], records[name]) if anchor.startswith("reference")
                    else (records[name], records[anchor]))
            r = compare_records(a, b).overall
            cells.append(f"{r.difference:+.3f} [{r.ci_low:+.2f}, {r.ci_high:+.2f}] "
                         f"({r.pairs} pairs)")
        rows.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def timing_table(rows: list[tuple[str, dict, float]]) -> str:
    """One row per run: its phases' seconds and its whole wall time; then the total."""
    out = ["| run | " + " | ".join(p.removesuffix("_s") + " s" for p in PHASES) + " | wall s |",
           "|---" * (len(PHASES) + 2) + "|"]
    for label, timing, wall in rows:
        out.append(f"| {label} | " + " | ".join(f"{timing.get(p, 0.0):.0f}" for p in PHASES)
                   + f" | {wall:.0f} |")
    total = sum(wall for *_, wall in rows)
    out.append("| **all** | " + " | ".join(
        f"{sum(t.get(p, 0.0) for _, t, _ in rows):.0f}" for p in PHASES)
               + f" | **{total:.0f}** ({total / 3600:.2f} h) |")
    return "\n".join(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--methods", nargs="*", default=list(BASELINES),
                    help="one quoted set of overrides per run (none: only --with runs)")
    ap.add_argument("--with", dest="with_runs", nargs="*", default=[],
                    help="finished run folders to add to the table (not re-run)")
    ap.add_argument("--publish", default=None)
    ap.add_argument("--notes", default="", help="a sentence for the page (how it ran)")
    args, overrides = ap.parse_known_args()
    bad = [o for o in overrides if "=" not in o]
    if bad:
        raise SystemExit(f"not a KEY=VALUE override: {' '.join(bad)}")
    # every run's config (and every --with folder) is checked before the first run starts
    try:
        configs = [(spec, compose(["suite=univtac", *overrides, *spec.split()]))
                   for spec in args.methods]
        for _, cfg in configs:
            plan_run(copy.deepcopy(cfg))
    except ValueError as exc:  # the harness's config errors (UsageError, ConfigError, ...)
        raise SystemExit(f"bad override: {exc}") from None
    missing = [r for r in args.with_runs if not (Path(r) / "summary.json").exists()]
    if missing:
        raise SystemExit(f"--with: no summary.json in {', '.join(missing)}")
    summaries, rows, failed, folders = [], [], [], []
    for spec, cfg in configs:
        t0 = time.perf_counter()
        try:
            summary_path = run(cfg)
        except Exception as exc:  # noqa: BLE001 - one failed run must not lose the others
            failed.append(f"{spec}: {type(exc).__name__}: {exc}")
            print(f"{spec} FAILED: {failed[-1]}", flush=True)
            continue
        wall = time.perf_counter() - t0
        summary = json.loads(Path(summary_path).read_text())
        summaries.append(summary)
        folders.append(Path(summary_path).parent)
        rows.append((spec, summary.get("timing", {}), wall))
        print(f"{spec}: {wall:.0f} s wall, mean success {summary['mean_success_rate']:.3f}",
              flush=True)
    earlier = [json.loads((Path(r) / "summary.json").read_text()) for r in args.with_runs]
    if not summaries and not earlier:
        raise SystemExit("no run to tabulate: every run failed, and no --with run\n"
                         + "\n".join(failed))
    # a --with run's wall time is the sum of its phases (the set did not time it)
    timing = timing_table(rows + [(Path(r).name, s.get("timing", {}),
                                   sum(s.get("timing", {}).get(p, 0.0) for p in PHASES))
                                  for r, s in zip(args.with_runs, earlier)])
    title, table, notes = methods_page(earlier + summaries, args.notes, " ".join(overrides))
    paired = paired_table(list(zip(earlier + summaries,
                                   [Path(r) for r in args.with_runs] + folders)))
    print(table, paired, timing, sep="\n\n")
    if args.publish:
        body = table
        if paired:
            body += ("\n\n## Paired on the same starts\n\nPooled over the tasks, episode by "
                     "episode on the same seeds: the difference in success rate with its 95% "
                     "Newcombe interval.\n\n" + paired)
        for summary in earlier + summaries:  # ViTaR's: what its residuals could have fixed
            if "diagnostics" in summary:
                body += (f"\n\n## Held-out branch groups of {run_label(summary)}\n\n"
                         "Training seeds; the oracle is the best of each group's branches.\n\n"
                         + format_oracle_table(summary))
        body += "\n\n## Wall time of the set, one run after the other\n\n" + timing
        print(f"published: {publish(args.publish, title, body, notes)}")
    if failed:
        raise SystemExit("failed runs (the others are above and in output_dir):\n"
                         + "\n".join(failed))


if __name__ == "__main__":
    main()
