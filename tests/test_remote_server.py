"""The HTTP/JSON base server (harness.bases.remote.server) under bad input: malformed,
oversized and out-of-order requests each get a 4xx and the server stays up (a fuzz test);
a request over its time limit gets 504; sessions are served at the same time."""

from __future__ import annotations

import json
import threading
import time

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from harness.bases.remote.server import MAX_REQUEST, BaseService
from tests.served_base import Served


@pytest.fixture(scope="module")
def service():
    s = BaseService("pybullet", 20.0, "nominal")
    yield s
    s.shutdown()


@pytest.fixture(scope="module")
def served(service):
    s = Served(service)
    yield s
    s.close()


def healthy(served: Served) -> bool:
    status, body = served.request("GET", "/health")
    return status == 200 and body["name"] == "scripted"


PATHS = st.sampled_from(["/health", "/reset", "/act", "/fork", "/close", "/", "/nope",
                         "/act/", "/reset?x=1", "//act"])
JSONISH = st.recursive(st.none() | st.booleans() | st.integers() | st.floats() | st.text(),
                       lambda inner: st.lists(inner, max_size=4)
                       | st.dictionaries(st.sampled_from(
                           ["task", "seed", "chunk_size", "session", "observation", "robot",
                            "step", "x"]), inner, max_size=4), max_leaves=12)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                  HealthCheck.function_scoped_fixture])
@given(method=st.sampled_from(["GET", "POST", "PUT", "DELETE", "PATCH"]), path=PATHS,
       body=st.one_of(JSONISH.map(lambda v: json.dumps(v).encode()), st.binary(max_size=64)))
def test_any_bad_request_gets_a_4xx_and_the_server_stays_up(served, method, path, body):
    status, reply = served.request(method, path, body if method != "GET" else None)
    if status != 200:
        assert 400 <= status < 500, (method, path, body, status, reply)
        assert reply is None or "error" in reply
    assert healthy(served)


def test_oversized_and_out_of_order_requests_are_4xx(served):
    status, _ = served.request("POST", "/act", b"x" * (MAX_REQUEST + 1),
                               {"Content-Type": "application/json"})
    assert status == 413
    status, reply = served.post("/act", {"session": "nope", "observation": {}})
    assert status == 404 and "unknown session" in reply["error"]
    status, reply = served.post("/reset", {"task": "lift_can", "seed": 1_000_000,
                                           "chunk_size": 8})
    assert status == 200
    session = reply["session"]
    status, reply = served.post("/act", {"session": session, "observation": {"step": 0}})
    assert status == 400 and "bad observation" in reply["error"]
    assert served.post("/close", {"session": session})[1] == {"closed": True}
    status, reply = served.post("/fork", {"session": session})
    assert status == 404  # closed: nothing to fork
    assert healthy(served)


class SlowService:
    """A service whose every call takes `seconds`."""

    def __init__(self, seconds: float) -> None:
        self.seconds, self.dropped = seconds, []

    def handle(self, method, path, payload):
        time.sleep(self.seconds)
        return {"ok": True}

    def drop(self, payload) -> None:
        self.dropped.append(payload)


def test_a_request_over_its_time_limit_gets_504_and_drops_its_session():
    service = SlowService(1.0)
    served = Served(service, request_timeout_s=0.2)
    try:
        t0 = time.perf_counter()
        status, reply = served.post("/act", {"session": "s1"})
        assert status == 504 and "request_timeout_s=0.2" in reply["error"]
        assert time.perf_counter() - t0 < 0.9
        assert service.dropped == [{"session": "s1"}]
    finally:
        served.close()


def test_sessions_are_served_at_the_same_time():
    """Four requests of 0.5 s each finish together, not one after another."""
    served = Served(SlowService(0.5))
    try:
        t0 = time.perf_counter()
        threads = [threading.Thread(target=served.post, args=("/act", {"session": str(k)}))
                   for k in range(4)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        assert time.perf_counter() - t0 < 1.5
    finally:
        served.close()
