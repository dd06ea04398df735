"""`base=remote`: the frozen base served by another process over HTTP. Against the real
`harness serve-base` (a subprocess on a free port), served episodes and branch groups are
bit-identical to in-process ones; against nothing, or a stub that is slow or speaks the
protocol badly, an episode is an error record that names the URL, returned quickly."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import numpy as np
import pytest

from harness.bases.remote.client import HttpJson, RemoteBase, RemoteSettings
from harness.bases.remote.server import BaseService, RequestError
from harness.bases.remote.wire import decode_observation, decode_png
from harness.bases.scripted import ScriptedReference
from harness.kernel.catalog import BASES
from harness.runtime.episode.branches import GroupSpec, collect_group
from harness.runtime.episode.method_api import Method
from harness.runtime.episode.protocol import load_realism
from harness.runtime.episode.rollout import RolloutConfig, observe, run_episode, start_episode
from harness.runtime.episode.simulator import make_sim
from harness.tasks import TASKS
from methods.reference import FrozenReference
from tests.served_base import served_base

ROOT = Path(__file__).resolve().parent.parent


# ------------------------------------------------------------------ fixtures
@pytest.fixture(scope="module")
def server(tmp_path_factory):
    """`harness serve-base` on a free port, this checkout's code; its URL."""
    with served_base(tmp_path_factory.mktemp("serve_base"), "realism=nominal") as url:
        yield url


@pytest.fixture(scope="module")
def sim():
    s = make_sim("pybullet")
    yield s
    s.close()


def health(url: str) -> dict:
    from urllib.request import urlopen

    with urlopen(url + "/health", timeout=5) as resp:
        return json.loads(resp.read())


class Recorder(Method):
    """The frozen base alone, keeping every base chunk it was given."""

    name = "recorder"

    def __init__(self) -> None:
        super().__init__()
        self.chunks: list[np.ndarray] = []

    def act(self, obs, base_chunk):
        self.chunks.append(np.array(base_chunk))
        return base_chunk


def outcome(rec) -> tuple:
    return (rec.success, rec.steps, rec.stop_reason, rec.progress, rec.unsafe,
            rec.clipped_actions, rec.max_press_mm, rec.max_slip_m, rec.error)


# ------------------------------------------------------------------ the real server
@pytest.mark.slow
def test_served_episodes_are_bit_identical_to_in_process_ones(server, sim):
    remote = RemoteBase(url=server)
    try:
        for name in TASKS.names():
            task = TASKS.get(name)()
            for seed in (1_000_000, 1_000_001):
                here, there = Recorder(), Recorder()
                a = run_episode(sim, task, here, ScriptedReference(), seed)
                b = run_episode(sim, task, there, remote, seed)
                assert outcome(b) == outcome(a), (name, seed, b.error)
                assert len(there.chunks) == len(here.chunks) > 0
                for x, y in zip(here.chunks, there.chunks):
                    assert np.array_equal(x, y), (name, seed)
    finally:
        remote.close()
    assert health(server)["sessions"] == 0, "close() must release the server's session"


def test_branch_groups_fork_the_served_session(server, sim):
    """Restored-state branches fork the base at a decision point: the remote one forks
    its server-side session, and the group equals the in-process one. Every fork is
    closed afterwards."""
    task = TASKS.get("lift_can")()
    spec = GroupSpec("lift_can", 0, 1001, ((0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -0.005),))
    local = collect_group(sim, task, ScriptedReference(), spec, RolloutConfig(), 3, "test", 0)
    remote = RemoteBase(url=server)
    try:
        served = collect_group(sim, task, remote, spec, RolloutConfig(), 3, "test", 0)
        assert health(server)["sessions"] == 1  # the base's own episode; forks closed
    finally:
        remote.close()
    assert served.to_dict() == local.to_dict()
    assert len(served.branches) == 2 and served.decision.step == 3


def test_a_different_hand_over_is_refused_not_served(server):
    """The server runs the nominal robot; a run under the physical profile reaches another
    hand-over, so the scripts the server would build are for another scene."""
    physical = make_sim("pybullet", realism=load_realism("physical"))
    remote = RemoteBase(url=server)
    try:
        rec = run_episode(physical, TASKS.get("wipe_board")(), FrozenReference(), remote,
                          1_000_000)
    finally:
        remote.close()
        physical.close()
    assert rec.stop_reason == "error" and "HTTP 409" in rec.error
    assert "hand-over differs" in rec.error and "realism=nominal" in rec.error


def test_observations_cross_the_wire_exactly_with_camera_images(sim):
    with StubBase() as stub:
        remote = RemoteBase(url=stub.url, cameras=["head"], image_width=64, image_height=48)
        task = TASKS.get("lift_can")()
        ep = start_episode(sim, task, remote, 1_000_000, RolloutConfig())
        obs = observe(sim, task, ep)
        chunk = remote.act(obs)
        remote.close()
    reset, act = stub.bodies("/reset")[0], stub.bodies("/act")[0]
    assert reset == {"task": "lift_can", "instruction": task.instruction,
                     "horizon": task.horizon, "seed": 1_000_000, "chunk_size": 8}
    assert chunk.shape == (8, 7) and not chunk.any()
    sent = act["observation"]
    assert sent["step"] == 0 and sent["proprio"] == obs.proprio().tolist()
    back = decode_observation(sent).robot
    assert np.array_equal(back.ee_pose.p, obs.robot.ee_pose.p)
    assert np.array_equal(back.ee_pose.q, obs.robot.ee_pose.q)
    assert np.array_equal(back.joint_positions, obs.robot.joint_positions)
    assert back.gripper_command == obs.robot.gripper_command
    image = decode_png(sent["images"]["head"])
    assert image.shape == (48, 64, 3)
    assert np.array_equal(image, obs.camera("head", 64, 48))
    assert set(sent["images"]) == {"head"}


def test_the_server_drops_the_least_recently_used_session_beyond_its_limit():
    service = BaseService(realism="nominal", max_sessions=2)
    try:
        reset = {"task": "lift_can", "instruction": "", "horizon": 100, "seed": 1,
                 "chunk_size": 8}
        first = service.handle("POST", "/reset", reset)["session"]
        second = service.handle("POST", "/fork", {"session": first})["session"]
        service.handle("POST", "/reset", reset)
        with pytest.raises(RequestError, match="unknown session .*evicted .*2 most recently"):
            service.handle("POST", "/fork", {"session": first})
        assert service.handle("POST", "/close", {"session": second}) == {"closed": True}
        with pytest.raises(RequestError, match="unknown task 'lift_cn'; valid: "):
            service.handle("POST", "/reset", dict(reset, task="lift_cn"))
    finally:
        service.shutdown()


# ------------------------------------------------------------------ failures
def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_dead_server_is_an_error_record_naming_the_url(sim):
    url = f"http://127.0.0.1:{free_port()}"  # nothing listens there
    t0 = time.monotonic()
    rec = run_episode(sim, TASKS.get("lift_can")(), FrozenReference(), RemoteBase(url=url),
                      1_000_000)
    assert time.monotonic() - t0 < 5
    assert rec.stop_reason == "error" and not rec.success
    assert f"base server {url} is unreachable" in rec.error


class StubBase:
    """A tiny protocol server in a thread: it answers /act with `act_reply` (a dict, or
    raw bytes) after `act_delay` s, and keeps every request body."""

    def __init__(self, act_reply=None, act_delay: float = 0.0, health_reply=None) -> None:
        self.act_reply = {"actions": [[0.0] * 7] * 8} if act_reply is None else act_reply
        self.act_delay, self.release = act_delay, threading.Event()
        self.health_reply = health_reply or {"name": "stub", "version": "0", "protocol": 1}
        self.received: list[tuple[str, dict]] = []
        stub = self

        class Handler(BaseHTTPRequestHandler):
            protocol_version = "HTTP/1.1"

            def do_GET(self):  # noqa: N802
                self._reply(stub.health_reply)

            def do_POST(self):  # noqa: N802
                body = json.loads(self.rfile.read(int(self.headers["Content-Length"])))
                stub.received.append((self.path, body))
                if self.path == "/act":
                    stub.release.wait(stub.act_delay)
                    self._reply(stub.act_reply)
                else:
                    self._reply({"session": "s", "closed": True})

            def _reply(self, reply):
                data = reply if isinstance(reply, bytes) else json.dumps(reply).encode()
                self.send_response(200)
                self.send_header("Content-Length", str(len(data)))
                self.end_headers()
                self.wfile.write(data)

            def log_message(self, *args):
                pass

        self.server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.server.daemon_threads = True
        self.url = f"http://127.0.0.1:{self.server.server_port}"

    def bodies(self, path: str) -> list[dict]:
        return [body for p, body in self.received if p == path]

    def __enter__(self) -> "StubBase":
        threading.Thread(target=self.server.serve_forever, args=(0.05,), daemon=True).start()
        return self

    def __exit__(self, *exc) -> None:
        self.release.set()  # a handler still sleeping on /act returns now
        self.server.shutdown()
        self.server.server_close()


def test_a_server_slower_than_timeout_s_is_an_error_not_a_hang(sim):
    with StubBase(act_delay=10.0) as stub:
        t0 = time.monotonic()
        rec = run_episode(sim, TASKS.get("lift_can")(), FrozenReference(),
                          RemoteBase(url=stub.url, timeout_s=0.3), 1_000_000)
        elapsed = time.monotonic() - t0
    assert elapsed < 3, f"took {elapsed:.1f} s against a timeout of 0.3 s"
    assert rec.stop_reason == "error" and rec.steps == 0
    assert f"base server {stub.url} did not answer POST /act within timeout_s=0.3 s" \
        in rec.error


@pytest.mark.parametrize("reply, needle", [
    ({"actions": [[0.0] * 6] * 8}, "row 0 has 6 entries"),
    ({"actions": [[0.0] * 7] * 5}, "got 5 rows"),
    ({"actions": [[0.0] * 6 + ["open"]] * 8}, "row 0 holds non-numbers ['open']"),
    ({"chunk": []}, "got ['chunk']"),
    (b"<html>oops</html>", "a body that is not JSON"),
])
def test_a_malformed_chunk_is_an_error_saying_what_is_wrong(sim, reply, needle):
    with StubBase(act_reply=reply) as stub:
        rec = run_episode(sim, TASKS.get("lift_can")(), FrozenReference(),
                          RemoteBase(url=stub.url), 1_000_000)
    assert rec.stop_reason == "error" and stub.url in rec.error
    assert needle in rec.error


def test_a_nan_action_from_the_server_ends_the_episode_as_invalid_not_as_an_error(sim):
    with StubBase(act_reply={"actions": [[float("nan")] * 7] * 8}) as stub:  # json: NaN
        rec = run_episode(sim, TASKS.get("lift_can")(), FrozenReference(),
                          RemoteBase(url=stub.url), 1_000_000)
    assert rec.stop_reason == "invalid_action" and rec.unsafe and rec.error is None


def test_a_server_of_another_protocol_version_is_refused(sim):
    with StubBase(health_reply={"name": "vla", "version": "9", "protocol": 2}) as stub:
        rec = run_episode(sim, TASKS.get("lift_can")(), FrozenReference(),
                          RemoteBase(url=stub.url), 1_000_000)
        assert not stub.bodies("/reset")
    assert rec.stop_reason == "error"
    assert f"base server {stub.url} speaks protocol 2; this harness speaks 1" in rec.error


# ------------------------------------------------------------------ settings
@pytest.mark.parametrize("settings, needle", [
    ({"timeout_s": -1}, "remote timeout_s must be a positive number of seconds, got -1"),
    ({"connect_timeout_s": 0}, "remote connect_timeout_s must be a positive number"),
    ({"timeout_s": float("inf")}, "got inf"),
    ({"url": "ftp://127.0.0.1:8777"}, "remote url must be http://HOST:PORT"),
    ({"url": "http://127.0.0.1:99999"}, "has a bad port"),
    ({"cameras": ["top"]}, "remote cameras ['top']: each one of head, wrist"),
    ({"image_width": 8}, "remote image_width must be an integer in [16, 1024], got 8"),
])
def test_bad_settings_are_refused_naming_the_value(settings, needle):
    with pytest.raises(ValueError) as err:
        RemoteBase(**settings)
    assert needle in str(err.value)


def test_remote_is_registered_with_its_settings_and_connects_to_nothing_when_built():
    assert "remote" in BASES and BASES.settings("remote") is RemoteSettings
    base = BASES.get("remote")(url=f"http://127.0.0.1:{free_port()}", cameras=["wrist"])
    assert base.remote.cameras == ("wrist",) and base.session is None
    base.close()  # nothing was opened: nothing to fail


def test_serve_base_refuses_bad_values_before_serving(capsys):
    from harness.cli import main

    assert main(["serve-base", "realism=mars"]) == 2
    assert "unknown realism 'mars'; valid: suite, nominal, physical" in capsys.readouterr().err
    assert main(["serve-base", "port=70000"]) == 2
    assert "port must be in [0, 65535]" in capsys.readouterr().err


def open_sessions(url: str) -> int:
    return HttpJson(RemoteSettings(url=url)).get("/health")["sessions"]


@pytest.mark.slow
@pytest.mark.parametrize("executor", ["serial", "processes"])
def test_harness_run_with_base_remote_exits_0_and_closes_its_sessions(server, tmp_path,
                                                                     executor):
    env = {k: v for k, v in os.environ.items() if k != "MLFLOW_TRACKING_URI"}
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), *filter(None, [env.get("PYTHONPATH")])])
    out = tmp_path / "out"
    open_before = open_sessions(server)
    res = subprocess.run(
        [sys.executable, "-m", "harness", "run", "suite=univtac", "method=reference",
         "protocol=smoke", "tasks=[lift_can]", "base=remote", f"base.url={server}",
         f"executor={executor}", "executor.workers=2", f"output_dir={out}",
         "run_name=remote", "progress_bar=false"],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    summary = json.loads((out / "remote" / "summary.json").read_text())
    assert summary["num_errors"] == 0 and summary["tasks"]["lift_can"]["episodes"] >= 1
    # every worker closed its base's session when its pool shut down
    assert open_sessions(server) == open_before
