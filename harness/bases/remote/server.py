"""The scripted reference served over the remote-base protocol (harness.runtime.
remote_protocol): the local stand-in for a VLA server, started by `harness serve-base`.

The scripted reference simulates its perception from the scene at the hand-over, so the
server keeps simulators of its own: on /reset it resets its copy of the task on the same
seed and starts a `ScriptedReference` on it exactly as the harness does in-process
(rollout.start_episode); /act rebuilds the observation's robot state from the JSON and
returns the script's chunk. Served episodes are then bit-identical to in-process ones, if
the server's simulator, control rate and realism profile are the run's: the first /act of
each episode checks the harness's hand-over state against the server's own and refuses a
mismatch, rather than serving a script built for another scene.
"""

from __future__ import annotations

import json
import secrets
import sys
import threading
import traceback
from collections import OrderedDict
from dataclasses import dataclass
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any

import numpy as np

from harness import __version__
from harness.bases.remote.wire import PROTOCOL_VERSION, decode_observation, encode_chunk
from harness.bases.scripted import ScriptedReference
from harness.kernel.sim import SimAdapter
from harness.kernel.types import RobotState
from harness.runtime.episode.protocol import load_realism, realism_of_task
from harness.runtime.episode.rollout import RolloutConfig, start_episode
from harness.runtime.episode.simulator import make_sim
from harness.tasks import TASKS
from harness.tasks.base import Task

# How far the harness's hand-over may be from the server's (m, and quaternion units): a
# different simulator or realism profile puts it millimetres away; the same one, exactly.
HANDOVER_TOLERANCE = 1e-6
SUITE_REALISM = "suite"  # each task under its suite's realism profile, as the runs use


class RequestError(ValueError):
    """A request the server refuses; `status` is its HTTP status."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status = status


@dataclass
class Session:
    base: ScriptedReference
    handover: RobotState | None  # the server's own, until the first /act has checked it


class ScriptedBaseService:
    """The protocol's endpoints over sessions of the scripted reference. Not thread-safe:
    the HTTP layer makes one call at a time (the simulators are shared by every session)."""

    def __init__(self, sim: str = "pybullet", control_hz: float = 20.0,
                 realism: str = SUITE_REALISM, max_sessions: int = 1024) -> None:
        self.sim_name, self.control_hz, self.realism = sim, control_hz, realism
        self.max_sessions = max_sessions
        # realism profile -> simulator, made now: a broken engine fails before serving
        profiles = ({realism_of_task(t) for t in TASKS.names()} if realism == SUITE_REALISM
                    else {realism})
        self.sims: dict[str, SimAdapter] = {
            p: make_sim(sim, control_hz, realism=load_realism(p)) for p in sorted(profiles)}
        self.tasks: dict[str, Task] = {}
        self.sessions: OrderedDict[str, Session] = OrderedDict()  # least recently used first

    def describe(self) -> str:
        return f"sim={self.sim_name}, control_hz={self.control_hz}, realism={self.realism}"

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
        return {"name": "scripted", "version": __version__, "protocol": PROTOCOL_VERSION,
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
        sim = self._sim(name)
        base = ScriptedReference()
        start_episode(sim, task, base, seed, RolloutConfig(chunk_size=chunk_size))
        return {"session": self._store(Session(base, sim.perceived_robot()))}

    def act(self, req: dict[str, Any]) -> dict[str, Any]:
        session = self._session(req)
        try:
            obs = decode_observation(req.get("observation"))
        except ValueError as exc:
            raise RequestError(400, f"bad observation: {exc}") from exc
        if session.handover is not None and obs.step == 0:
            self._check_handover(session.handover, obs.robot)
            session.handover = None
        return encode_chunk(session.base.act(obs))

    def fork(self, req: dict[str, Any]) -> dict[str, Any]:
        session = self._session(req)
        return {"session": self._store(Session(session.base.fork(), session.handover))}

    def close(self, req: dict[str, Any]) -> dict[str, Any]:
        return {"closed": self.sessions.pop(_get(req, "session", str), None) is not None}

    # ------------------------------------------------------------------ helpers
    def _sim(self, task: str) -> SimAdapter:
        profile = realism_of_task(task) if self.realism == SUITE_REALISM else self.realism
        return self.sims[profile]

    def _store(self, session: Session) -> str:
        key = secrets.token_hex(8)
        self.sessions[key] = session
        while len(self.sessions) > self.max_sessions:  # clients that never close
            self.sessions.popitem(last=False)
        return key

    def _session(self, req: dict[str, Any]) -> Session:
        key = _get(req, "session", str)
        if key not in self.sessions:
            raise RequestError(404, f"unknown session {key!r}: closed, or evicted (this "
                                    f"server keeps the {self.max_sessions} most recently "
                                    f"used)")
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
def make_server(service: ScriptedBaseService, host: str, port: int) -> ThreadingHTTPServer:
    """A threaded HTTP server (one thread per connection: each harness worker keeps one
    open) that hands requests to `service` one at a time."""
    lock = threading.Lock()

    class Handler(BaseHTTPRequestHandler):
        protocol_version = "HTTP/1.1"  # keep-alive: one connection per harness worker
        # headers and body are two writes: with Nagle's algorithm on, the body waits for
        # the client's delayed ACK, 40 ms a step
        disable_nagle_algorithm = True

        def do_GET(self) -> None:  # noqa: N802 - http.server's naming
            self._serve("GET")

        def do_POST(self) -> None:  # noqa: N802
            self._serve("POST")

        def _serve(self, method: str) -> None:
            status = 200
            try:
                payload = self._payload() if method == "POST" else None
                with lock:
                    reply = service.handle(method, self.path, payload)
            except RequestError as exc:
                status, reply = exc.status, {"error": str(exc)}
            except Exception as exc:  # the harness shows the message; the log the trace
                traceback.print_exc(file=sys.stderr)
                status, reply = 500, {"error": f"{type(exc).__name__}: {exc}"}
            body = json.dumps(reply).encode()
            self.send_response(status)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)

        def _payload(self) -> Any:
            length = self.headers.get("Content-Length")
            if length is None or not length.isdigit():
                raise RequestError(411, "a POST needs a Content-Length")
            try:
                return json.loads(self.rfile.read(int(length)))
            except ValueError as exc:
                raise RequestError(400, f"the body is not JSON: {exc}") from exc

        def log_message(self, format: str, *args: Any) -> None:  # noqa: A002
            pass  # a line per step would flood the log; errors go to stderr above

    server = ThreadingHTTPServer((host, port), Handler)
    server.daemon_threads = True
    return server


def serve(host: str = "127.0.0.1", port: int = 8777, sim: str = "pybullet",
          control_hz: float = 20.0, realism: str = SUITE_REALISM,
          max_sessions: int = 1024) -> None:
    """Serve until interrupted. The line `serving base scripted on http://HOST:PORT` is
    printed once the server accepts requests (port 0: a free port, named there)."""
    from threadpoolctl import threadpool_limits

    # One BLAS thread, as in every harness worker: the last bits of a linear solve depend
    # on the thread count, and the hand-over must be the harness's to the bit.
    threadpool_limits(1)
    service = ScriptedBaseService(sim, control_hz, realism, max_sessions)
    server = make_server(service, host, port)
    print(f"serving base scripted on http://{host}:{server.server_port} "
          f"({service.describe()})", flush=True)
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        server.server_close()
        service.shutdown()
