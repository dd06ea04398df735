"""`method=act` and `method=tactile_vla`: learn from the expert's demonstrations, then act
alone (they replace the frozen base's chunk; they do not adapt it).

learn() per task: the demonstrations (harness.runtime.records.demos: recorded once, reused by every
imitation method and run), then training as worker jobs, one task per worker. act(): the
same inputs as in training, read from the observations so far; a chunk predicted every step
and the action of this step averaged over every chunk that covers it (ACT's temporal
ensembling, weight exp(-m i) for the i-th oldest).
"""

from __future__ import annotations

import io
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from harness.kernel.types import Observation
from harness.runtime.episode.method_api import EpisodeInfo, Method, Privileged, TrainContext
from harness.runtime.execution.jobs import Job, WorkerContext
from harness.runtime.records.demos import (
    DemoSpec,
    collect_demos,
    demo_cost,
    load_demos,
    observation_record,
)
from methods.imitation.features import history, tokens
from methods.imitation.settings import ACTConfig, ImitationConfig, TactileVLAConfig
from methods.mlflow_models import save_mlflow_model
from methods.settings import variant_name


@dataclass(frozen=True)
class TrainJob(Job):
    """One task's policy trained on a worker: its weights (bytes), curves and seconds."""

    label: ClassVar[str] = "one task's imitation training"
    kept: ClassVar[bool] = True  # a task's whole training: a resumed run reuses it

    kind: str
    config: dict[str, Any]
    task: str
    demos: str  # the HDF5 file

    def run(self, ctx: WorkerContext) -> dict[str, Any]:
        import torch

        from methods.imitation.train import train

        cfg = CONFIGS[self.kind].from_dict(self.config)
        t0 = time.perf_counter()
        demos, _ = load_demos(Path(self.demos))
        model, curves = train(demos, cfg)
        buf = io.BytesIO()
        torch.save(model, buf)
        return {"task": self.task, "model": buf.getvalue(), "curves": curves,
                "seconds": time.perf_counter() - t0,
                "samples": int(sum(len(d["actions"]) for d in demos))}


class ImitationMethod(Method):
    trains = True
    standalone = True  # it reads only len(base_chunk): it may be another method's base
    kind = "abstract"

    def __init__(self, model_dir: str | None = None, **config: Any) -> None:
        super().__init__(**config)
        self.cfg: ImitationConfig = CONFIGS[self.kind].from_dict(config)
        self.model_dir = Path(model_dir) if model_dir else None
        self._models: dict[str, Any] = {}
        self.report: dict[str, Any] = {}

    # ================================================================== learning
    def learn(self, ctx: TrainContext) -> dict[str, Any]:
        t0 = time.perf_counter()
        paths = {task: collect_demos(ctx, task, self.cfg.demos) for task in ctx.tasks}
        collection = time.perf_counter() - t0
        t0 = time.perf_counter()
        config = {**self.cfg.to_dict(), "seed": ctx.model_seed(self.cfg.seed)}
        jobs = [TrainJob(self.kind, config, t, str(paths[t])) for t in ctx.tasks]
        for result in ctx.run(jobs):
            task = result["task"]
            path = ctx.work_dir / f"{task}.pt"
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(result["model"])
            ctx.log_artifact(path, "models")
            ctx.log_artifact(save_mlflow_model(self._model_file(path),
                                               ctx.work_dir / "mlflow" / task),
                             f"models/{task}/policy")
            ctx.register_model(f"models/{task}/policy", task)
            for name, curve in result["curves"].items():
                ctx.log_curve(f"train/{task}/{name}", curve)
            loss = result["curves"]["loss"]  # empty with steps=0 (the initialisation)
            self.report[task] = {"train_seconds": result["seconds"],
                                 "samples": result["samples"],
                                 "first_loss": loss[0] if loss else None,
                                 "last_loss": loss[-1] if loss else None}
        self.report["timing"] = {"collection_s": collection,
                                 "training_s": time.perf_counter() - t0}
        costs = [demo_cost(paths[t]) for t in ctx.tasks]  # counted when they were recorded
        self.report["cost"] = {
            "sim_steps": None if any(c["sim_steps"] is None for c in costs)
            else sum(c["sim_steps"] for c in costs),
            "demos": sum(c["demos"] for c in costs),
            "demo_steps": sum(c["demo_steps"] for c in costs),
            "gradient_steps": self.cfg.steps * len(ctx.tasks)}
        ctx.log_metrics({f"time/{k}": v for k, v in self.report["timing"].items()}, None)
        return {"model_dir": str(ctx.work_dir)}

    # ================================================================== deployment
    @staticmethod
    def _model_file(path: Path):
        import torch

        torch.set_num_threads(1)  # evaluation workers run in parallel
        return torch.load(path, weights_only=False)  # the run's own file

    def _model(self, task: str):
        if task not in self._models:
            if self.model_dir is None:
                raise RuntimeError(f"{self.name} has no trained models: run learn() first "
                                   f"(harness run method={self.name} does)")
            self._models[task] = self._model_file(self.model_dir / f"{task}.pt")
        return self._models[task]

    @classmethod
    def variant_of(cls, config: dict[str, Any]) -> str | None:
        """The settings that differ from the defaults, e.g. 'tactile=True,preset=small'."""
        return variant_name(CONFIGS[cls.kind], config)

    def frozen_parts(self) -> list[Any]:
        return list(self._models.values())

    def begin_episode(self, info: EpisodeInfo, privileged: Privileged | None) -> None:
        self._task = info.task
        self._spec = DemoSpec(info.task, 0, self.cfg.image_size if self.cfg.images else 0,
                              tactile_z=self.cfg.tactile)
        self._seen: list[dict[str, np.ndarray]] = []
        self._chunks: list[tuple[int, np.ndarray]] = []  # (step made, actions)

    def act(self, obs: Observation, base_chunk: np.ndarray) -> np.ndarray:
        import torch

        model = self._model(self._task)
        self._seen.append(observation_record(obs, self._spec))
        del self._seen[:-history(self.cfg)]  # only the tactile history's steps are read back
        stacked = {k: np.stack([s[k] for s in self._seen]) for k in self._seen[0]}
        inputs = {k: torch.as_tensor(v[-1:], dtype=torch.float32)
                  for k, v in tokens(stacked, self.cfg).items()}
        if "images" in inputs:
            inputs["images"] = inputs["images"] / 255.0
        with torch.no_grad():
            chunk = model.action_norm.inverse(model(inputs))[0].numpy().astype(float)
        self._chunks = [(s, c) for s, c in self._chunks if obs.step - s < len(c)]
        self._chunks.append((obs.step, chunk))
        now = np.stack([c[obs.step - s] for s, c in self._chunks])  # oldest first
        w = np.exp(-self.cfg.ensemble_m * np.arange(len(now)))
        out = np.repeat(chunk[-1:], len(base_chunk), axis=0)
        n = min(len(base_chunk), len(chunk))
        out[:n] = chunk[:n]
        out[0] = (w[:, None] * now).sum(0) / w.sum()
        return out


class ACT(ImitationMethod):
    name = "act"
    kind = "act"
    settings = ACTConfig
    smoke_settings = {"demos": 2, "steps": 20}


class TactileVLA(ImitationMethod):
    name = "tactile_vla"
    kind = "tactile_vla"
    settings = TactileVLAConfig
    smoke_settings = {"demos": 2, "steps": 20}


CONFIGS: dict[str, type[ImitationConfig]] = {"act": ACTConfig, "tactile_vla": TactileVLAConfig}
