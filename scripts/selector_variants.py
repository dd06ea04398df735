"""ViTaR's selector variants compared offline, on training seeds only.

    python scripts/selector_variants.py [run overrides...]      e.g. sim=maniskill tasks=[lift_can]

For every ablation that changes how a choice is made (the contact features, the EGM loss,
the RAM variant), EGM and RAM are trained on the same training groups `harness run
method=vitar` uses (reused from the run's dataset cache, or collected), and each selector's
choice is read against the held-out groups' branches: its success at those decision points
beside the base's, the base failures it fixes and the base successes it breaks. This is the
training-seed counterpart of `harness ablations`, which measures the same variants on the
evaluation cohort; defaults are chosen here, never there.
"""

from __future__ import annotations

import sys

import numpy as np
from oracle import training_context

from harness.commandline.compose import compose
from harness.kernel.catalog import METHODS
from harness.pipeline.plan import plan_run
from methods.vitar.commands.ablations import ABLATIONS
from methods.vitar.method import branch_diagnostics
from methods.vitar.policy import fit_policy

# the ablations whose choice differs from the full method's (the others change the scale,
# the restoration weights - a no-op where restores are exact - or the option set)
CHOICE_ABLATIONS = ("full", "wo_state", "egm_raw_score", "egm_pair_rank", "egm_gap",
                    "ram_egm_greedy", "ram_outcome_only", "ram_effect_only",
                    "ram_unweighted", "ram_two_stage")


def variant_config(name: str, overrides: list[str]):
    cfg = compose(["method=vitar", *ABLATIONS[name], *overrides])
    return METHODS.get("vitar")(**plan_run(cfg).worker.method_config).cfg


def main(overrides: list[str]) -> None:
    _, tasks, method, ctx, bounds = training_context(overrides)
    configs = {n: variant_config(n, overrides) for n in CHOICE_ABLATIONS}
    rows = {n: [] for n in configs}
    base = []
    print(f"{'variant':18s} " + " ".join(f"{t[:14]:>14s}" for t in tasks) + "    mean")
    for task in tasks:
        residuals, names = method._dictionary(task, ctx, bounds)
        train, held = method._groups(task, ctx, residuals, names)
        for name, cfg in configs.items():
            policy, _, _ = fit_policy(train, residuals, names, bounds, cfg)
            d = branch_diagnostics(policy, held)
            rows[name].append((d["chosen_success"], d["chosen_fixes"], d["chosen_breaks"]))
        base.append(d["base_success"])
    print(f"{'base':18s} " + " ".join(f"{b:14.2f}" for b in base) + f"  {np.mean(base):6.3f}")
    share = lambda v: " -- " if v is None else f"{v:.2f}"  # noqa: E731
    for name, cells in rows.items():
        print(f"{name:18s} " + " ".join(f"{s:.2f}/{share(f)}/{share(b)}".rjust(14)
                                        for s, f, b in cells)
              + f"  {np.mean([c[0] for c in cells]):6.3f}")
    print("cells: held-out success of the selector's choice / share of the base's failures "
          "it fixes / share of the base's successes it breaks")


if __name__ == "__main__":
    main(sys.argv[1:])
