"""A frozen base served over the remote-base protocol (harness.bases.remote.wire): the
local stand-in for a VLA server, started by `harness serve-base`. It serves the scripted
reference (the default) or any other base that needs no server of its own, such as a
frozen learned policy (`base=policy`), which reads the scene estimate and touch the client
sends.

The scripted reference simulates its perception from the scene at the hand-over, so the
server keeps simulators of its own: on /reset it resets its copy of the task on the same
seed and starts a `ScriptedReference` on it exactly as the harness does in-process
(rollout.start_episode); /act rebuilds the observation's robot state from the JSON and
returns the script's chunk. Served episodes are then bit-identical to in-process ones, if
the server's simulator, control rate and realism profile are the run's: the first /act of
each episode checks the harness's hand-over state against the server's own and refuses a
mismatch, rather than serving a script built for another scene.

The HTTP layer is aiohttp: requests larger than MAX_REQUEST get 413, a request that takes
longer than `request_timeout_s` gets 504 (and its session is dropped, being mid-call),
anything malformed a 4xx, and the server stays up. Sessions are served concurrently: a
simulator is locked only while a /reset builds an episode on it, a session only while it
is asked; the scripted base's /act never touches a simulator.
"""

from __future__ import annotations

import asyncio
import json
import secrets
import sys
import threading
import traceback
from collections import OrderedDict
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from harness import __version__
from harness.bases.remote.wire import PROTOCOL_VERSION, decode_observation, encode_chunk
from harness.kernel.catalog import BASES
from harness.kernel.sim import SimAdapter
from harness.kernel.types import RobotState
from harness.runtime.episode.base_api import BasePolicy
from harness.runtime.episode.method_api import EpisodeInfo
from harness.runtime.episode.protocol import load_realism, realism_of_task
from harness.runtime.episode.rollout import RolloutConfig, start_episode
from harness.runtime.episode.simulator import make_sim
from harness.tasks import TASKS
from harness.tasks.base import Task

# How far the harness's hand-over may be from the server's (m, and quaternion units): a
# different simulator or realism profile puts it millimetres away; the same one, exactly.
HANDOVER_TOLERANCE = 1e-6
SUITE_REALISM = "suite"  # each task under its suite's realism profile, as the runs use
SERVED_ELSEWHERE = ("remote", "openpi")  # bases that are clients themselves
MAX_REQUEST = 16 << 20  # bytes: two 224 x 224 PNG images in base64 are under 1 MB


class RequestError(ValueError):
    """A request the server refuses; `status` is its HTTP status."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status = status


@dataclass
class Session:
    base: BasePolicy
    handover: RobotState | None  # the server's own, until the first /act has checked it
    lock: threading.Lock = field(default_factory=threading.Lock)  # one call at a time


class BaseService:
    """The protocol's endpoints over sessions of one base, safe to call from many threads:
    a simulator is locked while /reset builds an episode on it (they are shared by every
    session), a session while it is asked, the session table while it changes.

    A privileged base (the scripted reference) simulates its perception from the scene, so
    /reset rebuilds the episode on the server's own simulator, as the harness does
    in-process; any other starts from the episode's facts alone. Each session's base is a
    fork of one built at start (a learned base's networks are loaded once, and shared)."""

    def __init__(self, sim: str = "pybullet", control_hz: float = 20.0,
                 realism: str = SUITE_REALISM, max_sessions: int = 1024,
                 base: str = "scripted", base_config: dict[str, Any] | None = None) -> None:
        if base in SERVED_ELSEWHERE:
            raise ValueError(f"base={base} is itself a client of a server; serve one of "
                             f"{', '.join(n for n in BASES.names() if n not in SERVED_ELSEWHERE)}")
        self.sim_name, self.control_hz, self.realism = sim, control_hz, realism
        self.max_sessions = max_sessions
        self.base_name = base
        self._prototype = BASES.get(base)(**(base_config or {}))
        # realism profile -> simulator, made now: a broken engine fails before serving (only
        # a privileged base rebuilds episodes; another never touches one)
        profiles: set[str] = set()
        if self._prototype.privileged:
            profiles = ({realism_of_task(t) for t in TASKS.names()}
                        if realism == SUITE_REALISM else {realism})
        self.sims: dict[str, SimAdapter] = {
            p: make_sim(sim, control_hz, realism=load_realism(p)) for p in sorted(profiles)}
        self.tasks: dict[str, Task] = {}
        self.sessions: OrderedDict[str, Session] = OrderedDict()  # least recently used first
        self._sim_locks = {p: threading.Lock() for p in self.sims}
        self._table = threading.Lock()

    def describe(self) -> str:
        return (f"base={self.base_name}, sim={self.sim_name}, control_hz={self.control_hz}, "
                f"realism={self.realism}")

    def handle(self, method: str, path: str, payload: Any) -> dict[str, Any]:
        routes = {("GET", "/health"): self.health, ("POST", "/reset"): self.reset,
                  ("POST", "/act"): self.act, ("POST", "/fork"): self.fork,
                  ("POST", "/close"): self.close}
        route = routes.get((method, path.split("?", 1)[0].rstrip("/") or "/"))
        if route is None:
            raise RequestError(404, f"no endpoint {method} {path}; valid: " +
                               ", ".join(f"{m} {p}" for m, p in routes))
        if method == "GET":
            return route()
        if not isinstance(payload, dict):
            raise RequestError(400, f"{path} takes a JSON object, got {payload!r}")
        return route(payload)

    # ------------------------------------------------------------------ endpoints
    def health(self) -> dict[str, Any]:
        return {"name": self.base_name, "version": __version__, "protocol": PROTOCOL_VERSION,
                "sim": self.sim_name, "control_hz": self.control_hz, "realism": self.realism,
                "sessions": len(self.sessions)}

    def reset(self, req: dict[str, Any]) -> dict[str, Any]:
        name = _get(req, "task", str)
        if name not in TASKS:
            raise RequestError(400, f"unknown task {name!r}; valid: {', '.join(TASKS.names())}")
        seed, chunk_size = _get(req, "seed", int), _get(req, "chunk_size", int)
        if seed < 0 or chunk_size < 1:
            raise RequestError(400, f"seed must be >= 0 and chunk_size >= 1, got seed={seed}, "
                                    f"chunk_size={chunk_size}")
        task = self.tasks.setdefault(name, TASKS.get(name)())
        base = self._prototype.fork()
        if base.privileged:  # it simulates its perception: the episode rebuilt here
            profile = self._profile(name)
            with self._sim_locks[profile]:
                sim = self.sims[profile]
                start_episode(sim, task, base, seed, RolloutConfig(chunk_size=chunk_size))
                handover = sim.perceived_robot()
        else:  # it starts from what the episode says, as in-process
            handover = None
            try:
                base.begin_episode(EpisodeInfo(task.name, task.instruction, task.horizon),
                                   None, chunk_size)
            except Exception as exc:  # e.g. a learned base with no model for the task
                raise RequestError(400, f"base {self.base_name} cannot start {name}: "
                                        f"{exc}") from exc
        return {"session": self._store(Session(base, handover))}

    def act(self, req: dict[str, Any]) -> dict[str, Any]:
        session = self._session(req)
        try:
            obs = decode_observation(req.get("observation"))
        except ValueError as exc:
            raise RequestError(400, f"bad observation: {exc}") from exc
        with session.lock:
            if session.handover is not None and obs.step == 0:
                self._check_handover(session.handover, obs.robot)
                session.handover = None
            return encode_chunk(session.base.act(obs))

    def fork(self, req: dict[str, Any]) -> dict[str, Any]:
        session = self._session(req)
        with session.lock:
            copy = Session(session.base.fork(), session.handover)
        return {"session": self._store(copy)}

    def close(self, req: dict[str, Any]) -> dict[str, Any]:
        key = _get(req, "session", str)
        with self._table:
            return {"closed": self.sessions.pop(key, None) is not None}

    def drop(self, req: Any) -> None:
        """Forget the session a request named, if any (a call that timed out mid-way)."""
        if isinstance(req, dict) and isinstance(req.get("session"), str):
            with self._table:
                self.sessions.pop(req["session"], None)

    # ------------------------------------------------------------------ helpers
    def _profile(self, task: str) -> str:
        return realism_of_task(task) if self.realism == SUITE_REALISM else self.realism

    def _store(self, session: Session) -> str:
        key = secrets.token_hex(8)
        with self._table:
            self.sessions[key] = session
            while len(self.sessions) > self.max_sessions:  # clients that never close
                self.sessions.popitem(last=False)
        return key

    def _session(self, req: dict[str, Any]) -> Session:
        key = _get(req, "session", str)
        with self._table:
            if key not in self.sessions:
                raise RequestError(404, f"unknown session {key!r}: closed, or evicted (this "
                                        f"server keeps the {self.max_sessions} most "
                                        f"recently used)")
            self.sessions.move_to_end(key)
            return self.sessions[key]

    def _check_handover(self, ours: RobotState, theirs: RobotState) -> None:
        off = max(float(np.max(np.abs(ours.ee_pose.p - theirs.ee_pose.p))),
                  float(np.max(np.abs(ours.ee_pose.q - theirs.ee_pose.q))),
                  abs(ours.gripper_command - theirs.gripper_command))
        if off > HANDOVER_TOLERANCE:
            raise RequestError(409, f"the harness's hand-over differs from this server's by "
                                    f"{off:.3g} (tolerance {HANDOVER_TOLERANCE}): serve with "
                                    f"the run's simulator, control rate and realism profile "
                                    f"(this server: {self.describe()})")

    def shutdown(self) -> None:
        for sim in self.sims.values():
            sim.close()
        self.sims.clear()


def _get(req: dict[str, Any], key: str, kind: type) -> Any:
    value = req.get(key)
    if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
        raise RequestError(400, f"{key!r} must be {kind.__name__}, got {value!r}")
    return value


# ------------------------------------------------------------------ HTTP
def make_app(service: BaseService, request_timeout_s: float = 30.0):
    """The aiohttp application: each request's service call runs on a thread of its own
    (sessions concurrently), within `request_timeout_s`."""
    from aiohttp import web

    pool = ThreadPoolExecutor(max_workers=32, thread_name_prefix="serve-base")

    def reply(status: int, body: dict[str, Any]):
        return web.json_response(body, status=status, dumps=json.dumps)

    async def handle(request: web.Request) -> web.Response:
        payload: Any = None
        try:
            if request.method == "POST":
                try:
                    payload = json.loads(await request.read())
                except ValueError as exc:
                    raise RequestError(400, f"the body is not JSON: {exc}") from exc
            elif request.method != "GET":
                raise RequestError(405, f"method {request.method} not allowed; GET or POST")
            loop = asyncio.get_running_loop()
            call = loop.run_in_executor(pool, service.handle, request.method,
                                        request.path_qs, payload)
            try:
                return reply(200, await asyncio.wait_for(call, request_timeout_s))
            except asyncio.TimeoutError:
                service.drop(payload)  # its state may be half-way through the call
                raise RequestError(504, f"{request.method} {request.path} took longer than "
                                        f"request_timeout_s={request_timeout_s} s; its "
                                        f"session is dropped") from None
        except RequestError as exc:
            return reply(exc.status, {"error": str(exc)})
        except web.HTTPException:
            raise  # aiohttp's own (413: the body is over MAX_REQUEST)
        except Exception as exc:  # noqa: BLE001 - the harness shows the message; the log the trace
            traceback.print_exc(file=sys.stderr)
            return reply(500, {"error": f"{type(exc).__name__}: {exc}"})

    app = web.Application(client_max_size=MAX_REQUEST)
    app.router.add_route("*", "/{tail:.*}", handle)
    app.on_cleanup.append(lambda _app: asyncio.get_running_loop().run_in_executor(
        None, pool.shutdown))
    return app


def serve(host: str = "127.0.0.1", port: int = 8777, sim: str = "pybullet",
          control_hz: float = 20.0, realism: str = SUITE_REALISM,
          max_sessions: int = 1024, request_timeout_s: float = 30.0,
          base: str = "scripted", base_config: dict[str, Any] | None = None) -> None:
    """Serve until interrupted. The line `serving base scripted on http://HOST:PORT` is
    printed once the server accepts requests (port 0: a free port, named there)."""
    from aiohttp import web
    from threadpoolctl import threadpool_limits

    # One BLAS thread, as in every harness worker: the last bits of a linear solve depend
    # on the thread count, and the hand-over must be the harness's to the bit.
    threadpool_limits(1)
    service = BaseService(sim, control_hz, realism, max_sessions, base, base_config)

    async def main() -> None:
        runner = web.AppRunner(make_app(service, request_timeout_s), access_log=None)
        await runner.setup()
        site = web.TCPSite(runner, host, port)
        await site.start()
        bound = runner.addresses[0][1]  # port 0: the one it took
        print(f"serving base {base} on http://{host}:{bound} ({service.describe()})",
              flush=True)
        try:
            await asyncio.Event().wait()
        finally:
            await runner.cleanup()

    try:
        asyncio.run(main())
    except KeyboardInterrupt:
        pass
    finally:
        service.shutdown()
