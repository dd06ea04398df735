"""Evidence that the RL baselines learn: each trained within its default budget (ViTaR's
branch collection in simulator steps) against its own untrained initialisation, on
held-out *training* seeds (no evaluation seed is touched). One command, prints the figures:

    python -m benchmarks.rl_learning                                # lift_can, both methods
    python -m benchmarks.rl_learning --tasks lift_can lift_bottle --episodes 100 \\
        --json rl.json --publish docs/results/rl_learning.md [run overrides: sim=...]

Training and evaluation use what `harness run method=<name> <overrides>` would (simulator
settings, rollout limits, base, realism). Per task and method: the budget (the rule's
number, what was used, and ViTaR's measured branch steps when `harness run method=vitar`
with the same overrides has cached its groups under <output_dir>/datasets), the training
curve (success and return over the first and last fifth of the training episodes, and the
value / critic loss over the first and last fifth of the updates), then success on the
held-out starts of the untrained initialisation (the same seed's model before any update:
PPO's near-uniform policy, SAC's zero residual = the base), the trained policy and the
frozen base alone, with the paired difference trained - untrained and Rec / Pres / Unsafe
against the base on the same starts (the paper's RL table's columns), and what the
deployed policies chose at their decisions.
"""

from __future__ import annotations

import argparse
import json
import time
from collections import Counter
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

from analysis.stats import matched_start, paired_difference, summarise
from harness.commandline.compose import compose
from harness.commandline.publish import publish
from harness.kernel.catalog import BASES, METHODS
from harness.pipeline.plan import Plan, plan_run
from harness.runtime.episode.method_api import TrainContext
from harness.runtime.episode.protocol import train_seed
from harness.runtime.episode.rollout import RolloutConfig, run_episode
from harness.runtime.episode.simulator import make_sim
from harness.runtime.execution import executors
from harness.tasks import TASKS
from methods.reference import FrozenReference
from methods.rl.method import START_OFFSET
from methods.rl.training import EPISODE_WINDOW

HELD_OUT = 90_000  # held-out training starts: train_seed(seed, HELD_OUT + i)
LOSS = {"ppo_option": "train/value_loss", "sac_residual": "train/critic_loss"}


def fifths(values: list[float]) -> tuple[float, float]:
    """Means of the first and the last fifth (at least one value each)."""
    if not values:
        return float("nan"), float("nan")
    k = max(1, len(values) // 5)
    return float(np.mean(values[:k])), float(np.mean(values[-k:]))


def planned(name: str, overrides: list[str]) -> tuple[dict, Plan]:
    """What `harness run method=<name> <overrides>` would run (its simulator settings,
    rollout limits, base and realism, and so ViTaR's dataset cache keys)."""
    cfg = compose([f"method={name}", *overrides])
    return cfg, plan_run(cfg)


def train(name: str, task: str, overrides: list[str], where: Path, budget: int | None
          ) -> dict[str, Any]:
    """`name` trained on `task` as a run would (budget None: its default); the settings to
    deploy it with, its report and its curves."""
    cfg, plan = planned(name, overrides)
    settings = dict(plan.worker.method_config)
    if budget is not None:
        settings["budget_steps"] = budget
    curves: dict[str, list[float]] = {}
    rollouts = replace(plan.worker, method=None, method_config={})
    ctx = TrainContext(sim=plan.worker.sim, engine=plan.worker.engine,
                       control_hz=plan.worker.control_hz, rollout=plan.worker.rollout,
                       tasks=(task,), seed=int(cfg["seed"]), work_dir=where,
                       cache_dir=Path(cfg["output_dir"]) / "datasets",
                       run=lambda jobs: executors.run("serial", rollouts, jobs),
                       base=plan.worker.base, realism=plan.worker.realism,
                       log_curve=lambda key, values: curves.__setitem__(key, list(values)))
    method = METHODS.get(name)(**settings)
    t0 = time.perf_counter()
    updates = method.learn(ctx)
    return {"settings": {**settings, **updates}, "report": method.report[task],
            "curves": {k.removeprefix(f"train/{task}/"): v for k, v in curves.items()},
            "seconds": time.perf_counter() - t0}


class Evaluator:
    """Episodes on the held-out training starts, in this process, on the run's simulator
    and base; for the RL methods, what they chose at their decisions."""

    def __init__(self, plan: Plan, seed: int, episodes: int) -> None:
        w = plan.worker
        self.sim = make_sim(w.sim, w.control_hz, w.engine, w.realism)
        self.base = BASES.get(w.base)(**w.base_config)
        self.rollout = RolloutConfig(**w.rollout)
        self.seeds = [train_seed(seed, HELD_OUT + i) for i in range(episodes)]

    def __call__(self, task: str, name: str | None = None, settings: dict | None = None
                 ) -> tuple[list, Counter]:
        method = METHODS.get(name)(**settings) if name else FrozenReference()
        recs = [run_episode(self.sim, TASKS.get(task)(), method, self.base, s, self.rollout)
                for s in self.seeds]
        errors = [r.error for r in recs if r.error]
        if errors:
            raise RuntimeError(f"{len(errors)} held-out episodes raised: {errors[0]}")
        return recs, getattr(method, "choices", Counter())


def one(name: str, task: str, args, evaluate: Evaluator, reference: list) -> dict[str, Any]:
    root = Path(args.out) / task / name
    untrained = train(name, task, args.overrides, root / "untrained", budget=0)
    trained = train(name, task, args.overrides, root / "trained", budget=args.budget)
    runs, chosen = {}, {}
    for label, r in (("untrained", untrained), ("trained", trained)):
        runs[label], choices = evaluate(task, name, r["settings"])
        total = max(1, sum(choices.values()))
        chosen[label] = {k: v / total for k, v in choices.most_common()}
    c = trained["curves"]
    return {
        "task": task, "method": name, "report": trained["report"],
        "training_s": trained["seconds"],
        "train_success": fifths(c.get("episode/success", [])),
        "train_return": fifths(c.get("episode/return", [])),
        "loss": fifths(c.get(LOSS[name], [])), "loss_name": LOSS[name],
        "success_curve": c.get("rollout/success_rate", []),
        "held_out": {label: summarise(recs) for label, recs in runs.items()},
        "chosen": chosen,
        "trained_minus_untrained": paired_difference(
            (a.success, b.success) for a, b in zip(runs["trained"], runs["untrained"])),
        "trained_vs_base": matched_start(runs["trained"], reference),
    }


def table(rows: list[dict], reference: dict[str, dict]) -> str:
    lines = ["| task | method | budget (rule) | used | ViTaR measured | episodes / decisions | "
             "train success first -> last fifth | train return | loss first -> last | "
             "held-out: untrained | trained | base | trained - untrained [95% CI] | "
             "Rec / Pres / Unsafe vs base |",
             "|" + "---|" * 14]
    for r in rows:
        rep, ho, d, m = r["report"], r["held_out"], r["trained_minus_untrained"], \
            r["trained_vs_base"]
        measured = rep.get("vitar_measured_steps")
        lines.append(
            f"| {r['task']} | {r['method']} | {rep['budget_steps']} ({rep['rule_steps']}) | "
            f"{rep['sim_steps']} | {measured if measured is not None else '-'} | "
            f"{rep['episodes']} / {rep['decisions']} | "
            f"{r['train_success'][0]:.2f} -> {r['train_success'][1]:.2f} | "
            f"{r['train_return'][0]:+.2f} -> {r['train_return'][1]:+.2f} | "
            f"{r['loss'][0]:.3f} -> {r['loss'][1]:.3f} ({r['loss_name'].split('/')[-1]}) | "
            f"{ho['untrained']['success_rate']:.2f} | {ho['trained']['success_rate']:.2f} | "
            f"{reference[r['task']]['success_rate']:.2f} | "
            f"{d['difference']:+.2f} [{d['ci_low']:+.2f}, {d['ci_high']:+.2f}] | "
            f"{_num(m['rec'])} / {_num(m['pres'])} / {m['unsafe']:.2f} |")
    return "\n".join(lines)


def _num(v) -> str:
    return "-" if v is None else f"{v:.2f}"


def choices_text(rows: list[dict]) -> str:
    """The share of decisions per choice, untrained and trained (top 3 each)."""
    out = []
    for r in rows:
        parts = [f"{label}: " + ", ".join(f"{k} {v:.2f}" for k, v in list(c.items())[:3])
                 for label, c in r["chosen"].items()]
        out.append(f"{r['task']} {r['method']} decisions chose  " + "  |  ".join(parts))
    return "\n".join(out)


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--tasks", nargs="+", default=["lift_can"])
    p.add_argument("--methods", nargs="+", default=["ppo_option", "sac_residual"])
    p.add_argument("--episodes", type=int, default=100, help="held-out training starts")
    p.add_argument("--budget", type=int, default=None,
                   help="simulator steps per task (default: the method's, by the rule)")
    p.add_argument("--out", default="runs/rl_learning", help="where the models go")
    p.add_argument("--json")
    p.add_argument("--publish")
    p.add_argument("overrides", nargs="*",
                   help="run overrides (sim=..., seed=..., output_dir=...: ViTaR's dataset "
                        "cache is read from <output_dir>/datasets)")
    args = p.parse_args(argv)
    for name in args.methods:
        METHODS.check(name)
        if METHODS.settings(name)().starts + START_OFFSET > HELD_OUT:
            raise SystemExit(f"{name}'s training starts reach the held-out ones ({HELD_OUT})")

    threadpool_limits(1)  # as in every worker
    t0 = time.perf_counter()
    cfg, plan = planned(args.methods[0], args.overrides)
    evaluate = Evaluator(plan, int(cfg["seed"]), args.episodes)
    reference = {t: evaluate(t)[0] for t in args.tasks}
    rows = [one(name, t, args, evaluate, reference[t]) for t in args.tasks
            for name in args.methods]
    ref_stats = {t: summarise(recs) for t, recs in reference.items()}
    text = table(rows, ref_stats)
    curves = "\n".join(f"{r['task']} {r['method']} success per logged update (last "
                       f"{EPISODE_WINDOW} episodes): "
                       + " ".join(f"{v:.2f}" for v in r["success_curve"]) for r in rows)
    footer = (f"{time.perf_counter() - t0:.0f} s on this machine ({plan.worker.sim}); "
              f"held-out starts: train_seed({cfg['seed']}, {HELD_OUT} + i), "
              f"i < {args.episodes}")
    print(text, curves, choices_text(rows), footer, sep="\n\n")
    if args.json:
        Path(args.json).write_text(json.dumps({"rows": rows, "reference": ref_stats},
                                              indent=2, default=float))
    if args.publish:
        body = f"{text}\n\n```\n{curves}\n\n{choices_text(rows)}\n```\n\n{footer}."
        print("published:", publish(args.publish, "RL baselines learning: trained vs "
                                    "untrained, held-out training seeds", body))


if __name__ == "__main__":
    main()
