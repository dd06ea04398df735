"""A frozen base served in openpi's websocket protocol: `harness serve-base
protocol=openpi`, the local stand-in for an openpi policy server (the scripted reference by
default, or a frozen learned policy: `base=policy`).

On connecting, a client gets the server's metadata (msgpack), then sends one dict per
inference and gets {"actions": (chunk_size, 7) float64} back; an error is a text frame,
as openpi's own server sends it. Each connection is a session of the remote-base service
(harness.bases.remote.server.BaseService): the first dict with `harness/episode`
starts its episode on the same seed, `harness/observation` is what it acts on, and a
first dict {"harness/fork": SESSION} makes the connection a copy of another's session
(restored-state branches). Episodes are then the in-process base's, bit for bit, when the
server runs the run's simulator, control rate and realism profile.
"""

from __future__ import annotations

import secrets
import sys
import threading
import traceback
from typing import Any

import numpy as np
from openpi_client import msgpack_numpy

from harness import __version__
from harness.bases.openpi.mapping import EPISODE_KEY, FORK_KEY, OBSERVATION_KEY, SESSION_KEY
from harness.bases.remote.server import BaseService, RequestError

MAX_MESSAGE = 64 << 20  # bytes: two 224 x 224 images and a state are under 1 MB


class OpenpiSessions:
    """Connections mapped onto the service's sessions (the service is thread-safe: each
    connection's thread calls it directly)."""

    def __init__(self, service: BaseService) -> None:
        self.service = service
        self._lock = threading.Lock()
        self._sessions: dict[str, str | None] = {}  # connection token -> service session

    def metadata(self, token: str) -> dict[str, Any]:
        with self._lock:
            self._sessions[token] = None
        return {"name": f"harness-{self.service.base_name}", "version": __version__,
                "harness": {"session": token, "forks": True,
                            "sim": self.service.sim_name,
                            "control_hz": self.service.control_hz,
                            "realism": self.service.realism}}

    def infer(self, token: str, obs: Any) -> dict[str, Any]:
        if not isinstance(obs, dict):
            raise RequestError(400, f"an inference takes a dict, got {type(obs).__name__}")
        if FORK_KEY in obs:
            return self._fork(token, obs[FORK_KEY])
        with self._lock:
            session = self._sessions.get(token)
        if session is None:
            episode = obs.get(EPISODE_KEY)
            if not isinstance(episode, dict):
                raise RequestError(400, f"the first inference of a connection needs "
                                        f"{EPISODE_KEY!r} (task, seed, chunk_size: this server "
                                        f"simulates the scripted base's perception), or "
                                        f"{FORK_KEY!r}")
            session = self.service.reset(episode)["session"]
            with self._lock:
                self._sessions[token] = session
        reply = self.service.act({"session": session, "observation": obs.get(OBSERVATION_KEY)})
        return {"actions": np.array(reply["actions"], dtype=np.float64)}

    def _fork(self, token: str, parent: Any) -> dict[str, Any]:
        with self._lock:
            source = self._sessions.get(parent) if isinstance(parent, str) else None
        if source is None:
            raise RequestError(404, f"no session {parent!r} to fork (its connection closed, "
                                    f"or it has not started an episode)")
        forked = self.service.fork({"session": source})["session"]
        with self._lock:
            self._sessions[token] = forked
        return {SESSION_KEY: token}

    def close(self, token: str) -> None:
        with self._lock:
            session = self._sessions.pop(token, None)
        if session is not None:
            self.service.close({"session": session})


def make_server(service: BaseService, host: str, port: int):
    """A websockets server, one thread per connection."""
    import websockets.sync.server

    sessions = OpenpiSessions(service)

    def handler(ws) -> None:
        token = secrets.token_hex(8)
        try:
            ws.send(msgpack_numpy.packb(sessions.metadata(token)))
            for message in ws:
                try:
                    if isinstance(message, str):
                        raise RequestError(400, "inferences are msgpack binary frames")
                    try:
                        obs = msgpack_numpy.unpackb(message)
                    except Exception as exc:  # msgpack's many error types
                        raise RequestError(400, f"not msgpack: {exc}") from exc
                    ws.send(msgpack_numpy.packb(sessions.infer(token, obs)))
                except RequestError as exc:
                    ws.send(f"HTTP {exc.status}: {exc}")
                except Exception as exc:  # noqa: BLE001 - the client shows it; the log the trace
                    traceback.print_exc(file=sys.stderr)
                    ws.send(f"{type(exc).__name__}: {exc}")
        finally:
            sessions.close(token)

    return websockets.sync.server.serve(handler, host, port, compression=None,
                                        max_size=MAX_MESSAGE)


def serve(host: str, port: int, sim: str, control_hz: float, realism: str,
          max_sessions: int, request_timeout_s: float = 30.0, base: str = "scripted",
          base_config: dict[str, Any] | None = None) -> None:
    """Serve until interrupted; prints `serving base scripted on ws://HOST:PORT` once it
    accepts connections (port 0: a free one, named there). `request_timeout_s` is not
    enforced here: openpi's clients keep their own deadline (base=openpi's timeout_s)."""
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)  # as in every harness worker: the hand-over must match to the bit
    service = BaseService(sim, control_hz, realism, max_sessions, base, base_config)
    server = make_server(service, host, port)
    print(f"serving base {base} on ws://{host}:{server.socket.getsockname()[1]} "
          f"(openpi protocol; {service.describe()})", flush=True)
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        server.shutdown()
        service.shutdown()
