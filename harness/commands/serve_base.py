"""`harness serve-base`: the scripted reference served as a frozen-base server, the local
stand-in for a VLA server (docs/remote_base.md): over the harness's HTTP/JSON protocol
(`harness run base=remote`) or openpi's websocket protocol (`base=openpi`). Episodes are
bit-identical to `base=scripted` when the server's simulator, control rate and realism
profile are the run's.

    harness serve-base                       # http://127.0.0.1:8777, PyBullet
    harness serve-base protocol=openpi       # ws://127.0.0.1:8000, openpi's protocol
    harness serve-base port=0                # a free port, printed on the first line
    harness serve-base sim=maniskill realism=physical
    harness serve-base base=policy model=runs:/RUN_ID   # a trained ACT, frozen, as the base
"""

from __future__ import annotations

from dataclasses import dataclass

from harness.bases.remote.server import SERVED_ELSEWHERE, SUITE_REALISM
from harness.commandline.command import Command
from harness.commandline.compose import DEFAULT_CONTROL_HZ, UsageError, check_names
from harness.commandline.settings import StoreSettings
from harness.kernel.catalog import BASES, SIMS
from harness.runtime.episode.protocol import realism_names
from harness.tasks import TASKS


@dataclass
class ServeBaseConfig(StoreSettings):
    base: str = "scripted"  # what is served: any base that is not itself a client
    model: str | None = None  # base=policy: its base.model (runs:/..., models:/..., latest:...)
    tasks: list[str] | None = None  # base=policy: the tasks served (null: every task)
    protocol: str = "http"  # http: base=remote's; openpi: openpi's websocket protocol
    host: str = "127.0.0.1"  # loopback only; 0.0.0.0 to serve other machines
    port: int | None = None  # the protocol's default (http 8777, openpi 8000); 0: a free one
    sim: str = "pybullet"
    control_hz: float = DEFAULT_CONTROL_HZ
    # "suite": each task under its suite's profile, as `harness run suite=...` runs it
    realism: str = SUITE_REALISM
    max_sessions: int = 1024  # least recently used sessions beyond this are dropped
    request_timeout_s: float = 30.0  # an HTTP request's limit (504 after it)

    def validate(self) -> None:
        super().validate()
        check_names(SIMS, [self.sim])
        check_names(BASES, [self.base])
        if self.base in SERVED_ELSEWHERE:
            raise UsageError(f"base={self.base} is a client of a server, not one; serve "
                             f"scripted or policy")
        if (self.base == "policy") != (self.model is not None):
            raise UsageError("model= names the trained models of base=policy, and only "
                             f"its; got base={self.base} model={self.model}")
        check_names(TASKS, list(self.tasks or []))
        self.check_choice("realism", [SUITE_REALISM, *realism_names()])
        self.check_choice("protocol", list(PORTS))
        if self.port is None:
            self.port = PORTS[self.protocol]
        if not 0 <= self.port <= 65535:
            raise UsageError(f"port must be in [0, 65535] (0: a free one), got {self.port}")
        if self.control_hz <= 0:
            raise UsageError(f"control_hz must be > 0, got {self.control_hz}")
        if self.request_timeout_s <= 0:
            raise UsageError(f"request_timeout_s must be > 0, got {self.request_timeout_s}")
        self.check_int("max_sessions")


PORTS = {"http": 8777, "openpi": 8000}  # the defaults of base=remote's and base=openpi's url


def serve_base(cfg: ServeBaseConfig) -> None:
    if cfg.protocol == "openpi":
        from harness.bases.openpi.server import serve
    else:
        from harness.bases.remote.server import serve
    config: dict = {}
    if cfg.model is not None:  # its models found and fetched now, as a run does
        from pathlib import Path

        from harness.pipeline.plan import prepare_base_config

        tasks = tuple(cfg.tasks or TASKS.names())
        config = prepare_base_config(cfg.base, {"model": cfg.model}, tasks, cfg.sim,
                                     cfg.store_uri(), Path(cfg.output_dir) / "bases")
    serve(cfg.host, cfg.port, cfg.sim, cfg.control_hz, cfg.realism, cfg.max_sessions,
          cfg.request_timeout_s, cfg.base, config)


COMMAND = Command("a frozen base as a server, for `run base=remote` (protocol=http) or\n"
                  "`run base=openpi` (protocol=openpi): base=scripted, or base=policy\n"
                  "model=runs:/ID; host=127.0.0.1 port=8777|8000 or 0 for a free one,\n"
                  "sim=pybullet realism=suite|nominal|physical",
                  serve_base, ServeBaseConfig)
