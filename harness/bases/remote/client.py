"""`base=remote`: the frozen base served by another process over HTTP/JSON - a real VLA
(OpenVLA-OFT, pi0.5) behind the protocol in harness.bases.remote.wire, or the local
stand-in `harness serve-base`, which serves the scripted reference.

Nothing connects when the base is built (a run builds it once to check its settings); the
first episode asks /health and checks the protocol version. Every request has a deadline
(`timeout_s`, on top of `connect_timeout_s` to connect), so a dead or stuck server ends the
episode as an error record naming the URL and the limit, never a hang. Requests are not
retried: /act advances the server's policy state, and a resent request could advance it
twice.
"""

from __future__ import annotations

import copy
import http.client
import json
import math
import socket
import time
import warnings
from dataclasses import dataclass
from typing import Any
from urllib.parse import urlsplit

import numpy as np

from harness.bases.remote.wire import (
    PROTOCOL_VERSION,
    RemoteBaseError,
    check_touch,
    encode_observation,
    episode_request,
    parse_chunk,
)
from harness.kernel.types import CAMERAS, Observation
from harness.runtime.episode.base_api import BasePolicy
from harness.runtime.episode.method_api import EpisodeInfo, Privileged


@dataclass(frozen=True)
class RemoteSettings:
    url: str = "http://127.0.0.1:8777"  # `harness serve-base`'s default address
    timeout_s: float = 10.0  # per request, from sending it to the last byte of the reply
    connect_timeout_s: float = 3.0
    # Cameras sent with every observation (CAMERAS: head, wrist). None by default: the
    # scripted server does not look, and rendering costs more than the rest of a step.
    cameras: tuple[str, ...] = ()
    image_width: int = 224  # OpenVLA's input resolution
    image_height: int = 224
    # The scene estimate and the tactile descriptors (m, z) with every observation: what a
    # learned policy served as the base reads (`harness serve-base base=policy`)
    scene: bool = False
    touch: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        parts = urlsplit(self.url)
        if parts.scheme not in ("http", "https") or not parts.hostname:
            raise ValueError(f"remote url must be http://HOST:PORT or https://..., got "
                             f"{self.url!r}")
        try:
            parts.port  # noqa: B018 - raises on a bad port
        except ValueError as exc:
            raise ValueError(f"remote url {self.url!r} has a bad port: {exc}") from exc
        for key in ("timeout_s", "connect_timeout_s"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                    not math.isfinite(value) or value <= 0:
                raise ValueError(f"remote {key} must be a positive number of seconds, got "
                                 f"{value!r}")
        cameras = tuple(self.cameras)
        unknown = [c for c in cameras if c not in CAMERAS]
        if unknown or len(set(cameras)) != len(cameras):
            raise ValueError(f"remote cameras {list(cameras)!r}: each one of "
                             f"{', '.join(CAMERAS)}, at most once")
        object.__setattr__(self, "cameras", cameras)  # Hydra gives a list
        object.__setattr__(self, "touch", check_touch(self.touch, "remote"))
        for key in ("image_width", "image_height"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, int) or not 16 <= value <= 1024:
                raise ValueError(f"remote {key} must be an integer in [16, 1024], got "
                                 f"{value!r}")


class HttpJson:
    """One keep-alive HTTP connection that sends JSON and returns JSON, with a deadline
    per request. Shared by a remote base and its forks (they are used one at a time)."""

    def __init__(self, settings: RemoteSettings) -> None:
        self.settings = settings
        parts = urlsplit(settings.url)
        self._secure = parts.scheme == "https"
        self._host, self._port = parts.hostname, parts.port
        self._prefix = parts.path.rstrip("/")
        self._conn: http.client.HTTPConnection | None = None

    @property
    def url(self) -> str:
        return self.settings.url

    def get(self, path: str) -> Any:
        return self._request("GET", path, None)

    def post(self, path: str, payload: dict[str, Any]) -> Any:
        return self._request("POST", path, payload)

    def close(self) -> None:
        if self._conn is not None:
            self._conn.close()
            self._conn = None

    def _connect(self) -> http.client.HTTPConnection:
        if self._conn is None:
            kind = http.client.HTTPSConnection if self._secure else http.client.HTTPConnection
            conn = kind(self._host, self._port, timeout=self.settings.connect_timeout_s)
            try:
                conn.connect()
            except TimeoutError as exc:
                raise RemoteBaseError(
                    f"base server {self.url} did not accept a connection within "
                    f"connect_timeout_s={self.settings.connect_timeout_s} s") from exc
            except OSError as exc:
                raise RemoteBaseError(
                    f"base server {self.url} is unreachable ({exc}); is it running? (the "
                    f"local stand-in: `harness serve-base`)") from exc
            # one small request per step: sent at once, not held back by Nagle's algorithm
            conn.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            self._conn = conn
        return self._conn

    def _request(self, method: str, path: str, payload: dict[str, Any] | None) -> Any:
        conn = self._connect()
        sock = conn.sock  # held: http.client drops conn.sock once a reply says it closes
        limit = self.settings.timeout_s
        deadline = time.monotonic() + limit

        def budget() -> None:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError
            sock.settimeout(left)

        body = None if payload is None else json.dumps(payload).encode()
        headers = {"Content-Type": "application/json", "Accept": "application/json"}
        try:
            budget()
            conn.request(method, self._prefix + path, body=body, headers=headers)
            budget()
            resp = conn.getresponse()
            data = bytearray()
            while True:  # read1 returns after one socket read: the deadline holds per byte
                budget()
                piece = resp.read1(1 << 16)
                if not piece:
                    break
                data += piece
            resp.close()  # done with this reply: the connection takes the next request
            if resp.will_close:
                self.close()
        except TimeoutError as exc:
            self.close()  # a late reply must not be read as the next request's
            raise RemoteBaseError(f"base server {self.url} did not answer {method} {path} "
                                  f"within timeout_s={limit} s") from exc
        except (OSError, http.client.HTTPException) as exc:
            self.close()
            raise RemoteBaseError(f"base server {self.url} failed on {method} {path}: "
                                  f"{type(exc).__name__}: {exc}") from exc
        return self._decode(method, path, resp.status, bytes(data))

    def _decode(self, method: str, path: str, status: int, data: bytes) -> Any:
        try:
            reply = json.loads(data)
        except ValueError:
            reply = None
        if not 200 <= status < 300:
            detail = reply.get("error") if isinstance(reply, dict) else None
            detail = detail or data[:300].decode(errors="replace")
            raise RemoteBaseError(f"base server {self.url} answered {method} {path} with "
                                  f"HTTP {status}: {detail}")
        if reply is None:
            raise RemoteBaseError(f"base server {self.url} answered {method} {path} with a "
                                  f"body that is not JSON: {data[:200]!r}")
        return reply


class RemoteBase(BasePolicy):
    """A frozen base behind the HTTP/JSON protocol (harness.bases.remote.wire).

    Declared privileged only to send the episode seed at /reset, which the scripted
    stand-in needs to rebuild the scene it simulates its perception from; it never reads
    the simulator. A real VLA server ignores the seed."""

    name = "remote"
    privileged = True
    settings = RemoteSettings

    def __init__(self, **config: Any) -> None:
        super().__init__(**config)
        self.remote = RemoteSettings(**config)
        self._http = HttpJson(self.remote)
        self._owns_http = True  # forks share the connection; only the original closes it
        self._checked = False
        self._session: str | None = None
        self._chunk_size = 0

    @property
    def session(self) -> str | None:
        return self._session

    def begin_episode(self, info: EpisodeInfo, privileged: Privileged | None,
                      chunk_size: int) -> None:
        if privileged is None:
            raise ValueError("the remote base sends the episode seed at /reset; it needs "
                             "the episode (it is declared privileged)")
        if not self._checked:
            self._check_server()
        self._close_session()
        reply = self._http.post("/reset", episode_request(info, privileged.episode.seed,
                                                          chunk_size))
        self._session, self._chunk_size = self._session_of(reply, "/reset"), int(chunk_size)

    def act(self, obs: Observation) -> np.ndarray:
        if self._session is None:
            raise RuntimeError("remote base: act before begin_episode")
        s = self.remote
        reply = self._http.post("/act", {
            "session": self._session,
            "observation": encode_observation(obs, s.cameras, s.image_width, s.image_height,
                                              s.scene, s.touch)})
        try:
            return parse_chunk(reply, self._chunk_size)
        except ValueError as exc:
            raise RemoteBaseError(f"base server {self.remote.url} returned a malformed chunk "
                                  f"from /act: {exc}") from exc

    def fork(self, memo: dict[int, Any] | None = None) -> "RemoteBase":
        """A copy continuing a copy of the server's session (POST /fork)."""
        clone = copy.copy(self)
        clone._owns_http = False
        if self._session is not None:
            reply = self._http.post("/fork", {"session": self._session})
            clone._session = self._session_of(reply, "/fork")
        return clone

    def close(self) -> None:
        try:
            self._close_session()
        except RemoteBaseError as exc:  # a session on a dead server is gone anyway
            warnings.warn(f"remote base: {exc}", stacklevel=2)
            self._session = None
        if self._owns_http:
            self._http.close()

    # ------------------------------------------------------------------ helpers
    def _check_server(self) -> None:
        health = self._http.get("/health")
        version = health.get("protocol") if isinstance(health, dict) else None
        if version != PROTOCOL_VERSION:
            raise RemoteBaseError(f"base server {self.remote.url} speaks protocol {version!r}; "
                                  f"this harness speaks {PROTOCOL_VERSION} "
                                  f"(docs/remote_base.md), /health said {health!r}")
        self._checked = True

    def _close_session(self) -> None:
        if self._session is not None:
            session, self._session = self._session, None
            self._http.post("/close", {"session": session})

    def _session_of(self, reply: Any, path: str) -> str:
        session = reply.get("session") if isinstance(reply, dict) else None
        if not isinstance(session, str) or not session:
            raise RemoteBaseError(f"base server {self.remote.url} answered {path} without a "
                                  f"session id: {reply!r}")
        return session
