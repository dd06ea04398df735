"""Trained networks as MLflow model directories, shared by every method that trains one."""

from __future__ import annotations

from pathlib import Path


def save_mlflow_model(module, path: Path) -> Path:
    """A frozen network as an MLflow model directory (loadable with mlflow.pytorch)."""
    import logging
    import shutil

    import mlflow.pytorch

    # its pickle-format warning, six times a run, is about loading untrusted files: these
    # are the run's own
    logging.getLogger("mlflow.pytorch").setLevel(logging.ERROR)

    if path.exists():
        shutil.rmtree(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # pickle format: pt2 would need an example input per network; requirements given so
    # MLflow does not spend seconds inferring them.
    mlflow.pytorch.save_model(module, str(path), serialization_format="pickle",
                              pip_requirements=["torch==2.13.0"])
    return path
