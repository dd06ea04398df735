"""Deployment: frozen EGM + RAM for one task, deciding from decision-time inputs only.

choice = the selector's top-1 over {base} U R (variants: EGM-greedy, two-stage); for a
residual, alpha = sigmoid(scale logit) (or the fixed scale), and the executed chunk is the
reference chunk + alpha d(u) on every action. z is asked for only when a residual is chosen
(it needs the tactile images, the expensive part of a reading).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from methods.vitar.models import EGM, Scale, Selector
from methods.vitar.settings import ViTaRConfig
from methods.vitar.targets import BASE
from methods.vitar.train import (
    RAM,
    Evidence,
    evidence,
    scale_input,
    selector_input,
    task_data,
    train_egm,
    train_ram,
)


@dataclass
class TaskPolicy:
    cfg: ViTaRConfig
    residuals: np.ndarray  # (K, 7)
    names: list[str]
    bounds: np.ndarray  # (7,) the safety bounds the features were normalised by in training
    candidates: torch.Tensor  # (1 + K, 8)
    egm: EGM
    selector: Selector | None
    scale: Scale

    def evidence(self, x: np.ndarray) -> Evidence:
        return evidence(self.egm, torch.tensor(x[None]), self.candidates)

    def choose(self, x: np.ndarray) -> tuple[int, Evidence]:
        ev = self.evidence(x)
        variant = self.cfg.ram
        if variant == "egm_greedy":
            return (int(np.argmax(ev.effects[0])) if ev.gate[0] >= 0.5 else BASE), ev
        with torch.no_grad():
            logits = self.selector(selector_input(torch.tensor(x[None]), self.candidates, ev,
                                                  variant))[0].numpy()
        if variant == "two_stage":
            return (1 + int(np.argmax(logits[1:])) if ev.gate[0] >= 0.5 else BASE), ev
        return int(np.argmax(logits)), ev

    def gain(self, x: np.ndarray, choice: int, z: Callable[[], np.ndarray]) -> float:
        if self.cfg.fixed_scale is not None:
            return float(self.cfg.fixed_scale)
        zz = torch.tensor(np.asarray(z(), dtype=np.float32)[None]) if self.cfg.use_z else None
        inp = scale_input(torch.tensor(x[None]), self.candidates[choice][None],
                          zz if zz is not None else torch.zeros(1, 0), self.cfg.use_z)
        with torch.no_grad():
            return float(torch.sigmoid(self.scale(inp))[0])

    # ------------------------------------------------------------------ persistence
    def save(self, path: Path) -> Path:
        path.parent.mkdir(parents=True, exist_ok=True)
        torch.save({"config": self.cfg.to_dict(), "residuals": self.residuals.tolist(),
                    "names": self.names, "bounds": self.bounds.tolist(),
                    "candidates": self.candidates,
                    "dims": {"state": self.egm.norm.mean.shape[0],
                             "selector": None if self.selector is None
                             else self.selector.norm.mean.shape[0],
                             "scale": self.scale.norm.mean.shape[0]},
                    "egm": self.egm.state_dict(),
                    "selector": None if self.selector is None else self.selector.state_dict(),
                    "scale": self.scale.state_dict()}, path)
        return path

    @staticmethod
    def load(path: Path) -> "TaskPolicy":
        raw = torch.load(path, weights_only=False)
        cfg = ViTaRConfig.from_dict(raw["config"])
        dims, cands = raw["dims"], raw["candidates"]
        egm = EGM(dims["state"], cands.shape[1], cfg.train.width)
        egm.load_state_dict(raw["egm"])
        selector = None
        if raw["selector"] is not None:
            selector = Selector(dims["selector"], cands.shape[0], cfg.train.width)
            selector.load_state_dict(raw["selector"])
        scale = Scale(dims["scale"], cfg.train.width)
        scale.load_state_dict(raw["scale"])
        for m in (egm, selector, scale):
            if m is not None:
                m.eval()
        return TaskPolicy(cfg, np.array(raw["residuals"]), raw["names"],
                          np.array(raw["bounds"]), cands, egm, selector, scale)


def fit_policy(groups: list, residuals: np.ndarray, names: list[str], bounds: np.ndarray,
               cfg: ViTaRConfig) -> tuple[TaskPolicy, list[float], RAM]:
    """EGM, then RAM on EGM's evidence, from one task's training groups: the deployable
    policy, EGM's loss curve and the RAM (with its curves)."""
    data = task_data(groups, residuals, bounds, cfg)
    egm, egm_curve = train_egm(data, cfg)
    ram = train_ram(data, evidence(egm, data.x, data.candidates), cfg)
    return (TaskPolicy(cfg, residuals, names, bounds, data.candidates, egm, ram.selector,
                       ram.scale), egm_curve, ram)
