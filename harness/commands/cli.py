"""The `harness` command.

    harness run [KEY=VALUE ...]   run a suite (suite=univtac method=vitar sim=pybullet
                                  base=scripted protocol=smoke episodes=5 executor=serial ...)
    harness list                  what can be named: suites, tasks, methods, bases, sims, ...
    harness config [KEY=VALUE]    print the resolved run config without running anything
    harness ui [KEY=VALUE ...]    open the MLflow UI on the store a run would use (port=5000)
    harness parity [KEY=VALUE]    expert and reference in every simulator, same seeds
                                  (sims=[...] tasks=[...] episodes=N workers=N publish=...)
    harness tactile [KEY=VALUE]   the tactile model's checks and picture strip per simulator
                                  (sims=[...] presses=N slip_seeds=N publish=...)
    harness ablations [KEY=VALUE] ViTaR's ablations, each a tracked run, and their table
                                  (names=[full,wo_tac,...] plus any `run` override)
    harness trials [KEY=VALUE]    the physical protocol: methods interleaved trial by trial
                                  (suite=physical methods=[reference,expert] sim=pybullet
                                  trials=20 verdict=simulator|operator resume=<session>)
    harness gallery [KEY=VALUE]   head-camera start and expert success, every task and sim
                                  (sims=[...] tasks=[...] output=docs/task_gallery.png)
    harness compare A B [KEY=VALUE] run B against run A on matched seeds, per task:
                                  IMPROVED / HELD / REGRESSED / UNDERPOWERED (exit 1 on
                                  REGRESSED); A, B: run folders, MLflow run ids or names,
                                  latest:method=...,sim=... (alpha=0.05 margin=0.10 output=)
    harness stability [KEY=VALUE] a finished ViTaR run's branch groups repeated K times
                                  (run=latest:method=vitar repeats=3 groups=N publish=)
    harness multiscale [KEY=VALUE] a ViTaR run's scale model on held-out states against
                                  every scale of A (run= no_tactile_run= states=35 repeats=3)
    harness report [KEY=VALUE]    the paper's tables and figures from the MLflow stores,
                                  port beside paper (stores=[runs] sim=pybullet
                                  output=docs/results/report)
    harness nightly [KEY=VALUE]   every method in every sim on the nightly suite against
                                  its accepted run; report in MLflow; exit 1 on REGRESSED
                                  (sims=[...] entries=[...] accept=true overrides=[...])
    harness merge shards=[A,B,...] shard folders of one run (harness run shard=i/n) joined
                                  into one run, its summary and MLflow runs (run_name=)
    harness sync RUN              send the MLflow writes a run queued while its tracking
                                  server was down (its mlflow_outbox/), once
    harness serve-base [KEY=VALUE] the scripted base over HTTP, for `run base=remote`
                                  (host=127.0.0.1 port=8777 or 0 for a free one,
                                  sim=pybullet realism=suite|nominal|physical)

Every command's arguments are Hydra overrides of its config. Any bad value exits with
status 2 and a message naming it and what is valid, before anything is written.
"""

from __future__ import annotations

import dataclasses
import importlib
import os
import sys
from pathlib import Path

from harness.commands.config import (
    UsageError,
    compose,
    compose_command,
    explicit_keys,
    group_options,
)

# The commands configured by one dataclass (the reports, the base server): each module has
# CONFIG (a dataclass with validate()) and RUN.
REPORTS = {"parity": "harness.commands.parity", "tactile": "harness.commands.tactile",
           "trials": "harness.commands.trials", "gallery": "harness.commands.gallery",
           "serve-base": "harness.commands.serve_base", "compare": "harness.commands.compare",
           "report": "harness.commands.report", "nightly": "harness.commands.nightly",
           "stability": "harness.commands.stability",
           "multiscale": "harness.commands.multiscale", "merge": "harness.commands.merge",
           "sync": "harness.commands.sync"}
RESUME_MAY_CHANGE = {"resume", "output_dir", "executor", "executor.workers", "executor.retries",
                     "executor.address",
                     "executor.job_timeout_s", "progress_bar",
                     "tracking.uri", "publish"}


def cmd_run(overrides: list[str]) -> int:
    from harness.commands.plan import ConfigError
    from harness.commands.run import run

    cfg = compose(overrides)
    if cfg.get("resume"):
        fixed = sorted(explicit_keys(overrides) - RESUME_MAY_CHANGE)
        if fixed:
            raise ConfigError(f"resume continues a run with its saved config; these cannot "
                              f"change: {', '.join(fixed)} (may change: "
                              f"{', '.join(sorted(RESUME_MAY_CHANGE - {'resume'}))})")
    run(cfg)
    return 0


def cmd_list(_: list[str]) -> int:
    from harness.runtime.executors import EXECUTORS
    from harness.tasks import TASKS

    print("suites:    " + ", ".join(group_options("suite")))
    print("tasks:     " + ", ".join(TASKS.names()))
    print("methods:   " + ", ".join(group_options("method")))
    print("bases:     " + ", ".join(group_options("base")))
    print("sims:      " + ", ".join(group_options("sim")))
    print("protocols: " + ", ".join(group_options("protocol")))
    print("realism:   " + ", ".join(group_options("realism")))
    print("executors: " + ", ".join(EXECUTORS))
    return 0


def cmd_config(overrides: list[str]) -> int:
    import yaml

    print(yaml.safe_dump(compose(overrides), sort_keys=False), end="")
    return 0


def cmd_ui(overrides: list[str]) -> int:
    from harness.runtime.tracking import resolve_tracking_uri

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


def positional_settings(module, name: str, args: list[str]) -> list[str]:
    """A command whose module names POSITIONAL settings (compare: its runs a, b) takes them
    as bare arguments, in order. An argument is a KEY=VALUE setting only when KEY is one of
    its settings: a run's name may itself hold '=' (tactile=True, latest:method=...)."""
    names = getattr(module, "POSITIONAL", ())
    if not names:
        return args
    keys = {f.name for f in dataclasses.fields(module.CONFIG)}
    is_setting = ["=" in a and a.partition("=")[0] in keys for a in args]
    bare = [a for a, s in zip(args, is_setting) if not s]
    if len(bare) > len(names):
        raise UsageError(f"{name} takes {len(names)} positional arguments "
                         f"({', '.join(names)}), got {len(bare)}: {bare}")
    return [f"{k}={v}" for k, v in zip(names, bare)] + [
        a for a, s in zip(args, is_setting) if s]


def cmd_report(name: str, overrides: list[str]) -> int:
    """A report command: its config composed and validated before anything runs. Its RUN
    may return an exit status (compare: 1 on a regression)."""
    module = importlib.import_module(REPORTS[name])
    overrides = positional_settings(module, name, overrides)
    cfg = module.CONFIG(**compose_command(module.CONFIG, overrides, name))
    cfg.validate()
    status = module.RUN(cfg)  # the others return the path of what they wrote
    return status if isinstance(status, int) else 0


def cmd_ablations(overrides: list[str]) -> int:
    from harness.commands.ablations import run_ablations

    run_ablations(overrides)
    return 0


COMMANDS = {"run": cmd_run, "list": cmd_list, "config": cmd_config, "ui": cmd_ui,
            "ablations": cmd_ablations,
            **{name: (lambda ov, n=name: cmd_report(n, ov)) for name in REPORTS}}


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
    from harness.commands.plan import ConfigError

    try:
        return COMMANDS[command](overrides)
    except (UsageError, ConfigError) as exc:
        print(f"harness: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
