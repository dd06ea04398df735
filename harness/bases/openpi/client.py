"""`base=openpi`: the frozen base is an openpi policy server (`scripts/serve_policy.py` of
openpi serving pi0, pi0.5 or a fine-tune; or `harness serve-base protocol=openpi`).

Built on the `openpi-client` package: its `WebsocketClientPolicy` connection and its
msgpack-numpy packing. Two things are added, because a run must never hang: a deadline
on connecting and on every inference. Each episode opens its own connection (the protocol
has no reset: a connection is a fresh policy state on a stateful server, and nothing is
lost on a stateless one). A restored-state branch forks the base: on a harness server
(its metadata says it forks) the new connection asks for a copy of the episode's session;
an openpi server keeps no state between inferences, so a new connection is the copy.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
from openpi_client import msgpack_numpy
from openpi_client.websocket_client_policy import WebsocketClientPolicy

from harness.bases.openpi.mapping import (
    FORK_KEY,
    SESSION_KEY,
    OpenpiSettings,
    chunk_of,
    request,
)
from harness.bases.remote.wire import RemoteBaseError, episode_request
from harness.kernel.types import Observation
from harness.runtime.episode.base_api import BasePolicy
from harness.runtime.episode.method_api import EpisodeInfo, Privileged


class _Connection(WebsocketClientPolicy):
    """openpi's client with deadlines: connecting (and the server's metadata) within
    connect_timeout_s, each inference within timeout_s."""

    def __init__(self, settings: OpenpiSettings) -> None:
        self._settings = settings
        super().__init__(host=settings.url, api_key=settings.api_key)

    def _wait_for_server(self):
        import websockets.sync.client

        s = self._settings
        headers = {"Authorization": f"Api-Key {s.api_key}"} if s.api_key else None
        try:
            conn = websockets.sync.client.connect(
                self._uri, compression=None, max_size=None, additional_headers=headers,
                open_timeout=s.connect_timeout_s, proxy=None,
                legacy=True)  # websockets 17: a connection kept across calls, not a with-block
            metadata = msgpack_numpy.unpackb(conn.recv(timeout=s.connect_timeout_s))
        except TimeoutError as exc:
            raise RemoteBaseError(f"openpi server {self._uri} did not connect and send its "
                                  f"metadata within connect_timeout_s={s.connect_timeout_s} "
                                  f"s") from exc
        except OSError as exc:
            raise RemoteBaseError(f"openpi server {self._uri} is unreachable ({exc}); is it "
                                  f"running? (the local stand-in: `harness serve-base "
                                  f"protocol=openpi`)") from exc
        return conn, metadata

    def infer(self, obs: dict) -> dict:
        s = self._settings
        try:
            self._ws.send(self._packer.pack(obs))
            response = self._ws.recv(timeout=s.timeout_s)
        except TimeoutError as exc:
            raise RemoteBaseError(f"openpi server {self._uri} did not answer within "
                                  f"timeout_s={s.timeout_s} s") from exc
        except Exception as exc:  # websockets' ConnectionClosed and friends
            raise RemoteBaseError(f"openpi server {self._uri} failed: {type(exc).__name__}: "
                                  f"{exc}") from exc
        if isinstance(response, str):  # openpi's servers send their errors as text
            raise RemoteBaseError(f"openpi server {self._uri} answered with an error: "
                                  f"{response[:2000]}")
        return msgpack_numpy.unpackb(response)

    def close(self) -> None:
        self._ws.close()


class OpenpiBase(BasePolicy):
    """A frozen base behind openpi's websocket protocol. Declared privileged only to send
    the episode seed in `harness/episode`, which the harness's stand-in needs to rebuild
    the scene; an openpi server ignores it, and the simulator is never read."""

    name = "openpi"
    privileged = True
    settings = OpenpiSettings

    def __init__(self, **config: Any) -> None:
        super().__init__(**config)
        self.openpi = OpenpiSettings(**config)
        self._conn: _Connection | None = None
        self._episode: dict[str, Any] = {}
        self._chunk_size = 0

    def begin_episode(self, info: EpisodeInfo, privileged: Privileged | None,
                      chunk_size: int) -> None:
        if privileged is None:
            raise ValueError("the openpi base sends the episode seed in harness/episode; it "
                             "needs the episode (it is declared privileged)")
        self.close()
        self._chunk_size = int(chunk_size)
        self._episode = episode_request(info, privileged.episode.seed, chunk_size)
        self._conn = _Connection(self.openpi)

    def act(self, obs: Observation) -> np.ndarray:
        if self._conn is None:
            raise RuntimeError("openpi base: act before begin_episode")
        reply = self._conn.infer(request(obs, self.openpi, self._episode))
        try:
            return chunk_of(reply, self.openpi, self._chunk_size)
        except ValueError as exc:
            raise RemoteBaseError(f"openpi server {self.openpi.url} returned a malformed "
                                  f"reply: {exc}") from exc

    def fork(self, memo: dict[int, Any] | None = None) -> "OpenpiBase":
        clone = copy.copy(self)
        clone._conn = None
        if self._conn is None:
            return clone
        clone._conn = _Connection(self.openpi)
        session = (self._conn.get_server_metadata().get("harness") or {}).get("session")
        if session is not None:  # a harness server: its copy of this episode's state
            reply = clone._conn.infer({FORK_KEY: session})
            if not isinstance(reply, dict) or SESSION_KEY not in reply:
                raise RemoteBaseError(f"openpi server {self.openpi.url} did not fork session "
                                      f"{session}: {reply!r}")
        return clone

    def close(self) -> None:
        if self._conn is not None:
            conn, self._conn = self._conn, None
            conn.close()

