"""`base=openpi` and `harness serve-base protocol=openpi`. openpi's own client
(`openpi_client.WebsocketClientPolicy`) gets the in-process base's chunks from the
harness's server; `base=openpi` against that server runs the in-process base's episodes and
branch groups bit for bit; a server that never answers, or answers badly, ends an episode
as an error record naming the URL."""

from __future__ import annotations

import re
import threading
import time

import numpy as np
import pytest

from harness.bases.openpi.client import OpenpiBase
from harness.bases.openpi.mapping import OpenpiSettings, chunk_of, request
from harness.bases.scripted import ScriptedReference
from harness.runtime.episode.branches import GroupSpec, collect_group
from harness.runtime.episode.rollout import RolloutConfig, observe, run_episode, start_episode
from harness.runtime.episode.simulator import make_sim
from harness.tasks import TASKS
from methods.reference import FrozenReference
from tests.served_base import served_base
from tests.test_remote_base import Recorder, outcome


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    """`harness serve-base protocol=openpi` on a free port, this checkout's code; its URL."""
    with served_base(tmp_path_factory.mktemp("serve_openpi"), "protocol=openpi",
                     "realism=nominal") as url:
        yield url


@pytest.fixture(scope="module")
def sim():
    s = make_sim("pybullet")
    yield s
    s.close()


def test_openpis_own_client_gets_the_in_process_chunks(server, sim):
    from openpi_client.websocket_client_policy import WebsocketClientPolicy

    task, cfg = TASKS.get("lift_can")(), RolloutConfig()
    base = ScriptedReference()
    ep = start_episode(sim, task, base, 1_000_000, cfg)
    episode = {"task": "lift_can", "instruction": task.instruction, "horizon": task.horizon,
               "seed": 1_000_000, "chunk_size": cfg.chunk_size}
    client = WebsocketClientPolicy(host=server)
    assert client.get_server_metadata()["harness"]["forks"] is True
    settings = OpenpiSettings(url=server)
    for _ in range(3):
        obs = observe(sim, task, ep)
        reply = client.infer(request(obs, settings, episode))
        assert reply["actions"].dtype == np.float64 and reply["actions"].shape == (8, 7)
        here = np.asarray(base.act(obs), dtype=float)
        assert np.array_equal(chunk_of(reply, settings, cfg.chunk_size), here)
        for action in here[:cfg.open_loop_steps]:
            sim.step(action)
    client._ws.close()


@pytest.mark.parametrize("name", ["lift_can", "insert_tube", "pull_out_key"])
def test_openpi_episodes_are_the_in_process_ones(server, sim, name):
    task, remote = TASKS.get(name)(), OpenpiBase(url=server)
    try:
        here, there = Recorder(), Recorder()
        a = run_episode(sim, task, here, ScriptedReference(), 1_000_001)
        b = run_episode(sim, task, there, remote, 1_000_001)
    finally:
        remote.close()
    assert outcome(b) == outcome(a), b.error
    assert len(there.chunks) == len(here.chunks) > 0
    assert all(np.array_equal(x, y) for x, y in zip(here.chunks, there.chunks))


def test_branch_groups_fork_the_served_session(server, sim):
    task = TASKS.get("lift_can")()
    spec = GroupSpec("lift_can", 0, 1001, ((0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -0.005),))
    local = collect_group(sim, task, ScriptedReference(), spec, RolloutConfig(), 3, "test", 0)
    remote = OpenpiBase(url=server)
    try:
        served = collect_group(sim, task, remote, spec, RolloutConfig(), 3, "test", 0)
    finally:
        remote.close()
    assert served.to_dict() == local.to_dict()


class SilentServer:
    """A websocket server that sends its metadata and then never answers (or answers
    `reply` once)."""

    def __init__(self, reply=None) -> None:
        import websockets.sync.server
        from openpi_client import msgpack_numpy

        self._stop = threading.Event()

        def handler(ws):
            ws.send(msgpack_numpy.packb({"name": "stub"}))
            for _ in ws:
                if reply is not None:
                    ws.send(reply if isinstance(reply, str) else msgpack_numpy.packb(reply))
                else:
                    self._stop.wait(30)

        self._server = websockets.sync.server.serve(handler, "127.0.0.1", 0, compression=None)
        self.url = f"ws://127.0.0.1:{self._server.socket.getsockname()[1]}"
        threading.Thread(target=self._server.serve_forever, daemon=True).start()

    def __enter__(self):
        return self

    def __exit__(self, *_):
        self._stop.set()
        self._server.shutdown()


@pytest.mark.parametrize("reply,message", [
    (None, "did not answer within timeout_s=0.5 s"),
    ("Traceback: boom", "answered with an error: Traceback: boom"),
    ({"actions": np.zeros((2, 7))}, "of shape (>= 8, >= 7) numbers, got float64 (2, 7)"),
    ({"action": np.zeros((8, 7))}, "expected a dict with 'actions', got ['action']"),
])
def test_a_server_that_fails_ends_the_episode_as_an_error_naming_it(sim, reply, message):
    with SilentServer(reply) as stub:
        remote = OpenpiBase(url=stub.url, timeout_s=0.5)
        t0 = time.perf_counter()
        rec = run_episode(sim, TASKS.get("lift_can")(), FrozenReference(), remote, 1_000_000)
        seconds = time.perf_counter() - t0
        remote.close()
    assert rec.stop_reason == "error" and stub.url in rec.error and message in rec.error
    assert seconds < 10


def test_nothing_listening_is_an_error_naming_the_url(sim):
    remote = OpenpiBase(url="ws://127.0.0.1:9", connect_timeout_s=2)
    rec = run_episode(sim, TASKS.get("lift_can")(), FrozenReference(), remote, 1_000_000)
    assert rec.stop_reason == "error" and "ws://127.0.0.1:9" in rec.error
    assert "serve-base protocol=openpi" in rec.error


@pytest.mark.parametrize("config,message", [
    ({"url": "http://127.0.0.1:8000"}, "openpi url must be ws://HOST:PORT"),
    ({"state": ["ee_pose"]}, "openpi state ['ee_pose']: each one of ee_position"),
    ({"images": {"top": "observation/image"}}, "cameras are head, wrist"),
    ({"action_scale": [1.0, 2.0]}, "action_scale must be 7 finite numbers"),
    ({"timeout_s": 0}, "timeout_s must be a positive number"),
])
def test_bad_settings_name_the_value(config, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        OpenpiSettings(**config)


def test_the_state_follows_the_mapping(sim):
    task, cfg = TASKS.get("lift_can")(), RolloutConfig()
    ep = start_episode(sim, task, ScriptedReference(), 1_000_000, cfg)
    obs = observe(sim, task, ep)
    s = OpenpiSettings(state=("ee_position", "gripper_command"), harness_keys=False,
                       prompt_key="task", state_key="state")
    out = request(obs, s, {})
    assert sorted(out) == ["state", "task"] and out["task"] == task.instruction
    assert np.array_equal(out["state"], np.concatenate([obs.robot.ee_pose.p,
                                                        [obs.robot.gripper_command]]))
