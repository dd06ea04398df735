"""`harness gallery`: every task in every simulator, as the head camera sees it at the
hand-over and at the expert's success, in one picture (docs/task_gallery.png by default).

Rows are tasks; each simulator has two columns, start and success. Each cell is one real
episode: the first evaluation seed, the task's suite realism profile, the scripted expert
run to its stop; a cell whose expert did not succeed says so in its label.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from harness.bases.scripted import ScriptedReference
from harness.commandline.command import Command
from harness.commandline.compose import check_names
from harness.commandline.settings import CommandSettings
from harness.kernel.catalog import SIMS
from harness.runtime.episode.expert import ScriptedExpert
from harness.runtime.episode.protocol import eval_seed, load_realism, realism_of_task
from harness.runtime.episode.rollout import run_episode
from harness.runtime.episode.simulator import make_sim
from harness.tasks import TASKS

LABEL = 18  # px of caption above each image


@dataclass
class GalleryConfig(CommandSettings):
    sims: list[str] = field(default_factory=SIMS.names)
    tasks: list[str] = field(default_factory=TASKS.names)
    output: str = "docs/task_gallery.png"
    width: int = 240
    height: int = 180
    seed: int = 0

    def validate(self) -> None:
        super().validate()
        check_names(SIMS, self.sims)
        check_names(TASKS, self.tasks)
        self.check_int("width", at_least=32)
        self.check_int("height", at_least=32)


def _captioned(img: np.ndarray, text: str) -> np.ndarray:
    head = np.full((LABEL, img.shape[1], 3), 255, np.uint8)
    cv2.putText(head, text, (3, LABEL - 5), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1,
                cv2.LINE_AA)
    return np.vstack([head, img])


def task_cells(sim_name: str, tasks: list[str], cfg: GalleryConfig) -> dict[str, tuple]:
    """(start image, end image, expert succeeded) per task, in one simulator."""
    cells = {}
    sims: dict[str, object] = {}
    try:
        for task_name in tasks:
            profile = realism_of_task(task_name)
            if profile not in sims:
                sims[profile] = make_sim(sim_name, realism=load_realism(profile))
            sim = sims[profile]
            task, seed = TASKS.get(task_name)(), eval_seed(cfg.seed, 0)
            task.reset(sim, seed)
            start = sim.render("head", cfg.width, cfg.height)
            rec = run_episode(sim, task, ScriptedExpert(), ScriptedReference(), seed)
            cells[task_name] = (start, sim.render("head", cfg.width, cfg.height), rec.success)
    finally:
        for sim in sims.values():
            sim.close()
    return cells


def make_gallery(cfg: GalleryConfig, echo=print) -> Path:
    per_sim = {s: task_cells(s, cfg.tasks, cfg) for s in cfg.sims}
    rows = []
    for t in cfg.tasks:
        row = []
        for s in cfg.sims:
            start, end, ok = per_sim[s][t]
            row.append(_captioned(start, f"{t} | {s} | start"))
            row.append(_captioned(end, f"{s} | expert {'success' if ok else 'FAILED'}"))
        rows.append(np.hstack(row))
    picture = np.vstack(rows)
    out = Path(cfg.output)
    out.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(out), cv2.cvtColor(picture, cv2.COLOR_RGB2BGR)):
        raise OSError(f"could not write {out}")
    echo(f"gallery: {out} ({len(cfg.tasks)} tasks x {len(cfg.sims)} simulators)")
    return out


# `harness gallery`: its config (validated before anything runs) and what runs it
COMMAND = Command("head-camera start and expert success, every task and sim\n"
                  "(sims=[...] tasks=[...] output=docs/task_gallery.png)",
                  make_gallery, GalleryConfig)
