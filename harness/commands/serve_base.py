"""`harness serve-base`: the scripted reference served over the remote-base protocol, the
local stand-in for a VLA server (docs/remote_base.md). `harness run base=remote` then runs
against it; episodes are bit-identical to `base=scripted` when the server's simulator,
control rate and realism profile are the run's.

    harness serve-base                       # http://127.0.0.1:8777, PyBullet
    harness serve-base port=0                # a free port, printed on the first line
    harness serve-base sim=maniskill realism=physical
"""

from __future__ import annotations

from dataclasses import dataclass

from harness.bases.remote.server import SUITE_REALISM, serve
from harness.commandline.command import Command
from harness.commandline.compose import DEFAULT_CONTROL_HZ, UsageError, check_names
from harness.commandline.settings import CommandSettings
from harness.kernel.catalog import SIMS
from harness.runtime.episode.protocol import realism_names


@dataclass
class ServeBaseConfig(CommandSettings):
    host: str = "127.0.0.1"  # loopback only; 0.0.0.0 to serve other machines
    port: int = 8777  # base=remote's default url; 0: a free port
    sim: str = "pybullet"
    control_hz: float = DEFAULT_CONTROL_HZ
    # "suite": each task under its suite's profile, as `harness run suite=...` runs it
    realism: str = SUITE_REALISM
    max_sessions: int = 1024  # least recently used sessions beyond this are dropped

    def validate(self) -> None:
        super().validate()
        check_names(SIMS, [self.sim])
        self.check_choice("realism", [SUITE_REALISM, *realism_names()])
        if not 0 <= self.port <= 65535:
            raise UsageError(f"port must be in [0, 65535] (0: a free one), got {self.port}")
        if self.control_hz <= 0:
            raise UsageError(f"control_hz must be > 0, got {self.control_hz}")
        self.check_int("max_sessions")


def serve_base(cfg: ServeBaseConfig) -> None:
    serve(cfg.host, cfg.port, cfg.sim, cfg.control_hz, cfg.realism, cfg.max_sessions)


COMMAND = Command("the scripted base over HTTP, for `run base=remote` (host=127.0.0.1\n"
                  "port=8777 or 0 for a free one, sim=pybullet realism=suite|nominal|physical)",
                  serve_base, ServeBaseConfig)
