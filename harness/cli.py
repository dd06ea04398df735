"""The `harness` command.

    harness run [KEY=VALUE ...]   run a suite (Hydra overrides: suite=univtac method=vitar
                                  sim=pybullet protocol=smoke episodes=5 executor=serial ...)
    harness list                  what can be named: suites, tasks, methods, sims, ...
    harness ui [KEY=VALUE ...]    open the MLflow UI on the store a run would use
    harness config [KEY=VALUE]    print the resolved config without running anything
    harness parity [KEY=VALUE]    expert and reference in every simulator, same seeds
                                  (sims=[...] tasks=[...] episodes=N workers=N ...)
    harness tactile [KEY=VALUE]   the tactile model's checks and picture strip per simulator
                                  (sims=[...] presses=N slip_seeds=N output_dir=...)
    harness ablations [KEY=VALUE] ViTaR's ablations, each a tracked run, and their table
                                  (names=[full,wo_tac,...] plus any `run` override)
    harness trials [KEY=VALUE]    the physical protocol: methods interleaved trial by trial
                                  (suite=physical methods=[reference,expert] sim=pybullet
                                  trials=20 verdict=simulator|operator resume=<session>)
    harness gallery [KEY=VALUE]   head-camera start and expert success, every task and sim
                                  (sims=[...] tasks=[...] output=docs/task_gallery.png)

Any bad value exits with status 2 and a message naming it and what is valid, before
anything is written.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any

CONF_DIR = Path(__file__).resolve().parent / "conf"
GROUPS = ("sim", "method", "protocol", "executor", "realism")


class UsageError(ValueError):
    pass


def group_options(group: str) -> list[str]:
    return sorted(p.stem for p in (CONF_DIR / group).glob("*.yaml"))


def compose(overrides: list[str]) -> dict[str, Any]:
    """The resolved config as plain data; unknown groups, options or keys fail loudly."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.errors import HydraException
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    for ov in overrides:
        if "=" not in ov:
            raise UsageError(f"override {ov!r} is not KEY=VALUE")
        key, value = ov.split("=", 1)
        key = key.lstrip("+~")
        if key in GROUPS and value not in group_options(key):
            raise UsageError(f"unknown {key} {value!r}; valid: {', '.join(group_options(key))}")
    try:
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base=None):
            cfg = hydra_compose(config_name="config", overrides=overrides)
    except (HydraException, OmegaConfBaseException) as exc:
        lines = [ln.strip() for ln in str(exc).strip().splitlines() if ln.strip()]
        raise UsageError(" ".join(lines[:2])) from exc
    return OmegaConf.to_container(cfg, resolve=True)  # type: ignore[return-value]


def _explicit_keys(overrides: list[str]) -> set[str]:
    return {ov.split("=", 1)[0].lstrip("+~") for ov in overrides if "=" in ov}


RESUME_MAY_CHANGE = {"resume", "output_dir", "executor", "executor.workers", "progress_bar",
                     "tracking.uri"}


def cmd_run(overrides: list[str]) -> int:
    from harness.runner import ConfigError, run

    cfg = compose(overrides)
    if cfg.get("resume"):
        fixed = sorted(_explicit_keys(overrides) - RESUME_MAY_CHANGE)
        if fixed:
            raise ConfigError(f"resume continues a run with its saved config; these cannot "
                              f"change: {', '.join(fixed)} (may change: "
                              f"{', '.join(sorted(RESUME_MAY_CHANGE - {'resume'}))})")
    run(cfg)
    return 0


def cmd_list(_: list[str]) -> int:
    from adapters import ADAPTERS
    from harness.executors import EXECUTORS
    from harness.protocol import suite_names
    from harness.tasks import TASKS
    from methods import METHODS

    print("suites:    " + ", ".join(suite_names()))
    print("tasks:     " + ", ".join(TASKS.names()))
    print("methods:   " + ", ".join(METHODS.names()))
    print("sims:      " + ", ".join(ADAPTERS.names()))
    print("protocols: " + ", ".join(group_options("protocol")))
    print("realism:   " + ", ".join(group_options("realism")))
    print("executors: " + ", ".join(EXECUTORS))
    return 0


def cmd_config(overrides: list[str]) -> int:
    import yaml

    print(yaml.safe_dump(compose(overrides), sort_keys=False), end="")
    return 0


def cmd_ui(overrides: list[str]) -> int:
    from harness.tracking import resolve_tracking_uri

    port = "5000"
    rest = []
    for ov in overrides:
        if ov.startswith("port="):
            port = ov.split("=", 1)[1]
        else:
            rest.append(ov)
    cfg = compose(rest)
    uri = resolve_tracking_uri(cfg["tracking"].get("uri"), Path(cfg["output_dir"]))
    print(f"MLflow UI for {uri} on http://127.0.0.1:{port}")
    os.execvp(sys.executable, [sys.executable, "-m", "mlflow", "ui", "--backend-store-uri", uri,
                               "--host", "127.0.0.1", "--port", port])
    return 0  # not reached


def _report_command(module: str, config_class: str, runner: str, overrides: list[str]) -> int:
    """A KEY=VALUE report (parity, tactile): its config validated before anything runs."""
    import importlib

    mod = importlib.import_module(module)
    try:
        cfg = getattr(mod, config_class).from_overrides(overrides)
    except ValueError as exc:
        raise UsageError(str(exc)) from exc
    getattr(mod, runner)(cfg)
    return 0


def cmd_parity(overrides: list[str]) -> int:
    return _report_command("harness.parity", "ParityConfig", "run_parity", overrides)


def cmd_tactile(overrides: list[str]) -> int:
    return _report_command("harness.tactile.report", "TactileReportConfig", "run_report",
                           overrides)


def cmd_trials(overrides: list[str]) -> int:
    return _report_command("harness.trials", "TrialsConfig", "run_trials", overrides)


def cmd_gallery(overrides: list[str]) -> int:
    return _report_command("harness.gallery", "GalleryConfig", "make_gallery", overrides)


def cmd_ablations(overrides: list[str]) -> int:
    from results.ablations import run_ablations

    try:
        run_ablations(overrides)
    except ValueError as exc:
        raise UsageError(str(exc)) from exc
    return 0


COMMANDS = {"run": cmd_run, "list": cmd_list, "config": cmd_config, "ui": cmd_ui,
            "parity": cmd_parity, "tactile": cmd_tactile, "ablations": cmd_ablations,
            "trials": cmd_trials, "gallery": cmd_gallery}


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(__doc__)
        return 0 if argv else 2
    command, overrides = argv[0], argv[1:]
    if command not in COMMANDS:
        print(f"harness: unknown command {command!r}; valid: {', '.join(COMMANDS)}",
              file=sys.stderr)
        return 2
    from harness.runner import ConfigError

    try:
        return COMMANDS[command](overrides)
    except (UsageError, ConfigError) as exc:
        print(f"harness: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
