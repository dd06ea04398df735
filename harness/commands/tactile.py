"""`harness tactile`: is the tactile signal there, and the same in every simulator?

Per simulator: the press-and-drag probe rendered to a PNG strip (both pads, marker arrows),
its descriptors at the end of each phase, texture detection (held-out accuracy of a
logistic regression on z, smooth against ridged block), the slip lead time on lift_can
with too little grip, and the tactile cost per control step. Then the cross-simulator
spread of the probe's descriptors against the stated tolerances. Writes tactile.json,
tactile.md and the PNGs, and logs all to MLflow (experiment `tactile`).

    harness tactile                                   # every simulator
    harness tactile sims=[pybullet] presses=40 slip_seeds=3
    harness tactile publish=docs/results/tactile.md   # ... and the table, stamped, there
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from harness.checks import tactile_checks as checks
from harness.checks.probe import press_and_drag
from harness.commandline.command import Command
from harness.commandline.compose import check_names
from harness.commandline.settings import PublishSettings, StoreSettings
from harness.kernel.catalog import SIMS
from harness.runtime.episode.protocol import eval_seed
from harness.runtime.episode.simulator import make_sim
from harness.tactile.strip import render_strip, save_png


@dataclass
class TactileReportConfig(StoreSettings, PublishSettings):
    sims: list[str] = field(default_factory=SIMS.names)
    presses: int = 80  # texture presses per simulator; 60% train the classifier
    slip_seeds: int = 10  # lift_can starts of the slip-lead check

    def validate(self) -> None:
        super().validate()
        check_names(SIMS, self.sims)
        self.check_int("presses", at_least=4)
        self.check_int("slip_seeds")


TACTILE_NOTES = """Per simulator: texture detection (held-out accuracy of a logistic
regression on z, smooth against ridged block gripped at 10-30 N), the slip lead (steps at
20 Hz from the first coherent marker shift to the can's loss, lift_can at 80% of the grip
that holds it), the tactile cost per control step (both pads, default resolution), and the
mirror asymmetry of the symmetric press-and-drag probe. Then the cross-simulator spread of
the probe's descriptors against the tolerances the tests enforce."""


def strip_frames(frames) -> list[tuple[str, object]]:
    """The press's last frame, every drag frame, and the start, middle and end of slip."""
    seq = frames.sequence
    press = [i for i, (ph, _) in enumerate(seq) if ph == "press"][-1:]
    drag = [i for i, (ph, _) in enumerate(seq) if ph == "drag"]
    slip = [i for i, (ph, _) in enumerate(seq) if ph == "slip"]
    picks = press + drag + [slip[0], slip[len(slip) // 2], slip[-1]]
    return [(f"{seq[i][0]} {i + 1}", seq[i][1]) for i in picks]


def measure_sim(name: str, cfg: TactileReportConfig, out_dir: Path) -> dict:
    sim = make_sim(name)
    try:
        frames = press_and_drag(sim)
        png = save_png(render_strip(strip_frames(frames)), out_dir / f"tactile_strip_{name}.png")
        features = checks.probe_features(frames)
        mirror = max(abs(v) for ph in features.values()
                     for k, v in ph.items() if k.startswith("diff/"))
        x, y = checks.texture_presses(sim, cfg.presses)
        accuracy = checks.held_out_accuracy(x, y, n_train=int(0.6 * cfg.presses))
        leads = [checks.slip_lead(sim, eval_seed(0, i)) for i in range(cfg.slip_seeds)]
        cost = checks.tactile_cost_ms(sim)
    finally:
        sim.close()
    lead_steps = [s.lead_steps for s in leads if s.lead_steps is not None]
    return {"strip": str(png), "probe": features, "mirror_max_mm": mirror,
            "texture_accuracy": accuracy, "texture_held_out": cfg.presses - int(0.6 * cfg.presses),
            "slip": [asdict(s) | {"lead_steps": s.lead_steps} for s in leads],
            "slip_lead_steps_mean": float(np.mean(lead_steps)) if lead_steps else None,
            "slip_detected_before_loss": f"{len(lead_steps)}/{len(leads)}",
            **cost}


def format_report(report: dict) -> str:
    rows = ["| sim | texture acc (held out) | slip lead (steps @20 Hz) | detected | "
            "ms/step markers | ms/step images | mirror max (mm) |", "|---|---|---|---|---|---|---|"]
    for sim, r in report["sims"].items():
        lead = r["slip_lead_steps_mean"]
        rows.append(f"| {sim} | {r['texture_accuracy']:.2f} ({r['texture_held_out']}) | "
                    f"{'-' if lead is None else f'{lead:.1f}'} | "
                    f"{r['slip_detected_before_loss']} | "
                    f"{r['tactile_ms_per_step_markers']:.1f} | "
                    f"{r['tactile_ms_per_step_images']:.1f} | {r['mirror_max_mm']:.3f} |")
    if "spread" in report:
        rows += ["", "| phase | feature | spread across sims | tolerance | ok |",
                 "|---|---|---|---|---|"]
        for phase, names in report["spread"].items():
            for name, spread in names.items():
                tol = checks.CROSS_SIM_TOLERANCE[phase][name]
                rows.append(f"| {phase} | {name} | {spread:.3f} | {tol:.2f} | "
                            f"{'yes' if spread <= tol + 1e-12 else 'NO'} |")
    return "\n".join(rows)


def run_report(cfg: TactileReportConfig, echo=print) -> Path:
    out_dir = Path(cfg.output_dir) / f"tactile__{datetime.now(timezone.utc):%Y%m%dT%H%M%S}"
    out_dir.mkdir(parents=True, exist_ok=True)
    report: dict = {"config": asdict(cfg), "sims": {}}
    for name in cfg.sims:
        report["sims"][name] = measure_sim(name, cfg, out_dir)
    if len(cfg.sims) > 1:
        report["spread"] = checks.cross_sim_spread(
            {s: r["probe"] for s, r in report["sims"].items()})
    (out_dir / "tactile.json").write_text(json.dumps(report, indent=2))
    table = format_report(report)
    (out_dir / "tactile.md").write_text(table + "\n")
    _log(cfg, report, out_dir)
    echo(table)
    for name, r in report["sims"].items():
        echo(f"strip ({name}): {r['strip']}")
    echo(f"tactile report: {out_dir / 'tactile.json'}")
    cfg.publish_page("The tactile signal in every simulator", table, TACTILE_NOTES, echo)
    return out_dir / "tactile.json"


def _log(cfg: TactileReportConfig, report: dict, out_dir: Path) -> None:
    metrics = {}
    for sim, r in report["sims"].items():
        for key in ("texture_accuracy", "mirror_max_mm", "tactile_ms_per_step_update",
                    "tactile_ms_per_step_markers", "tactile_ms_per_step_images"):
            metrics[f"tactile/{sim}/{key}"] = r[key]
        if r["slip_lead_steps_mean"] is not None:
            metrics[f"tactile/{sim}/slip_lead_steps"] = r["slip_lead_steps_mean"]
    for phase, names in report.get("spread", {}).items():
        for name, spread in names.items():
            metrics[f"tactile/spread/{phase}/{name.replace('/', '_')}"] = spread
    strips = [r["strip"] for r in report["sims"].values()]
    cfg.log_report("tactile", out_dir.name, metrics, [*strips, out_dir / "tactile.md"],
                   out_dir / "tactile.json")


COMMAND = Command("the tactile model's checks and picture strip per simulator\n"
                  "(sims=[...] presses=N slip_seeds=N publish=...)",
                  run_report, TactileReportConfig)
