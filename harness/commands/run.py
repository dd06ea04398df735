"""`harness run [KEY=VALUE ...]`: run a suite, every phase (harness.pipeline.phases).

    harness run suite=univtac method=vitar sim=pybullet base=scripted protocol=smoke
    harness run resume=<run name>      # continue a killed run with its saved config
"""

from __future__ import annotations

from harness.commandline.command import Command
from harness.commandline.compose import compose, explicit_keys
from harness.pipeline.phases import Run
from harness.pipeline.plan import ConfigError

# What a resumed run may be given anew: how it runs and where it reports, not what it runs.
RESUME_MAY_CHANGE = {"resume", "output_dir", "executor", "executor.workers", "executor.retries",
                     "executor.address", "executor.job_timeout_s", "progress_bar",
                     "tracking.uri", "publish", "portable"}  # portable: checked, see phases


def run_command(overrides: list[str]) -> int:
    cfg = compose(overrides)
    if cfg.get("resume"):
        fixed = sorted(explicit_keys(overrides) - RESUME_MAY_CHANGE)
        if fixed:
            raise ConfigError(f"resume continues a run with its saved config; these cannot "
                              f"change: {', '.join(fixed)} (may change: "
                              f"{', '.join(sorted(RESUME_MAY_CHANGE - {'resume'}))})")
    Run(cfg).execute()
    return 0


COMMAND = Command("run a suite (suite=univtac method=vitar sim=pybullet base=scripted\n"
                  "protocol=smoke episodes=5 executor=serial resume=<run> ...)", run_command)
