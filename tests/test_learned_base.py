"""`base=policy`: a trained ACT as the frozen base. Its forks carry its temporal-ensembling
buffer, so a branch continued from a restored state equals the same continuation run
straight; the model is found in an MLflow store by run, by registry version and by tags,
and a bad reference is refused naming what would do."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from harness.bases.learned import LearnedBase
from harness.commandline.compose import compose
from harness.pipeline.method_training import registered_model_name
from harness.pipeline.plan import ConfigError, plan_run, prepare_base
from harness.runtime.episode.branches import _fork, follow_base
from harness.runtime.episode.rollout import RolloutConfig, start_episode
from harness.runtime.episode.simulator import make_sim
from harness.runtime.records.demos import DemoSpec, observation_record
from harness.runtime.records.tracking import Tracker
from harness.tasks import TASKS
from methods.imitation.settings import ACTConfig
from methods.imitation.train import train

TASK, SEED = "lift_can", 1003


@pytest.fixture(scope="module")
def sim():
    s = make_sim("pybullet")
    yield s
    s.close()


@pytest.fixture(scope="module")
def act_dir(sim, tmp_path_factory) -> Path:
    """An ACT trained for a few steps on one real lift_can rollout of the scripted base (a
    real network on real observations; how well it acts does not matter here)."""
    from harness.bases.scripted import ScriptedReference
    from harness.runtime.episode.rollout import observe

    task, base, cfg = TASKS.get(TASK)(), ScriptedReference(), RolloutConfig()
    ep = start_episode(sim, task, base, 1_000_000, cfg)
    spec, obs_rows, actions = DemoSpec(TASK, 0, image_size=0, tactile_z=False), [], []
    for _ in range(12):
        obs = observe(sim, task, ep)
        action = np.asarray(base.act(obs), dtype=float)[0]
        obs_rows.append(observation_record(obs, spec))
        actions.append(action)
        sim.step(action)
    demo = {"seed": 0, "actions": np.array(actions),
            "obs": {k: np.stack([r[k] for r in obs_rows]) for k in obs_rows[0]}}
    model, _ = train([demo], ACTConfig(steps=3))
    folder = tmp_path_factory.mktemp("act")
    torch.save(model, folder / f"{TASK}.pt")
    return folder


def act_base(act_dir: Path) -> LearnedBase:
    return LearnedBase(model="runs:/local", resolved={TASK: {
        "run_id": "local", "method": "act", "method_config": {}, "model_dir": str(act_dir)}})


def run_on(sim, task, ep, base, steps: int, cfg: RolloutConfig) -> list[np.ndarray]:
    """The base's own actions for `steps` control steps from where the episode is."""
    from harness.runtime.episode.rollout import observe

    done = []
    while len(done) < steps:
        for action in np.asarray(base.act(observe(sim, task, ep)))[:cfg.open_loop_steps]:
            sim.step(action)
            done.append(np.array(action))
            if len(done) == steps:
                break
    return done + [sim.state().pose_vector()]


def test_a_branch_from_a_restored_state_continues_the_frozen_act_as_run_straight(sim, act_dir):
    task, cfg = TASKS.get(TASK)(), RolloutConfig()
    base = act_base(act_dir)
    ep = start_episode(sim, task, base, SEED, cfg)
    follow_base(sim, task, ep, base, cfg, 6)
    straight = run_on(sim, task, ep, base, 10, cfg)

    base = act_base(act_dir)
    ep = start_episode(sim, task, base, SEED, cfg)
    follow_base(sim, task, ep, base, cfg, 6)
    snap = sim.snapshot()
    ep_k, base_k = _fork(ep, base)
    run_on(sim, task, ep, base, 10, cfg)  # the original runs on: its buffer moves
    sim.restore(snap)
    assert all(np.array_equal(a, b) for a, b in zip(run_on(sim, task, ep_k, base_k, 10, cfg),
                                                    straight))
    # the fork shares the network (nothing copied that training fixed) ...
    assert base_k._for(TASK).frozen_parts()[0] is base._for(TASK).frozen_parts()[0]
    # ... and without the fork's copy of the buffer, the continuation is another one
    sim.restore(snap)
    moved = run_on(sim, task, ep, base, 10, cfg)
    assert not all(np.array_equal(a, b) for a, b in zip(moved, straight))
    sim.release(snap)


def test_a_run_of_a_method_that_needs_a_base_cannot_be_one(sim, act_dir, tmp_path):
    store = f"sqlite:///{tmp_path}/mlflow.db"
    tracker = Tracker(store, tmp_path)
    run = tracker.start_parent(tracker.experiment("univtac"), "vitar-run",
                               {"method": {"name": "vitar"}, "sim": {"name": "pybullet"}},
                               {"method": "vitar"})
    cfg = compose(["method=reference", "base=policy", f"base.model=runs:/{run}",
                       f"tasks=[{TASK}]", f"output_dir={tmp_path}"])
    with pytest.raises(ConfigError, match="method 'vitar', which needs a base itself; a base "
                                          "can be a run of act, tactile_vla"):
        prepare_base(plan_run(cfg), store, tmp_path / "bases")


def logged_act_run(tracker: Tracker, act_dir: Path, name: str) -> str:
    """A finished ACT run in the store, its model logged and registered as a run logs it."""
    run = tracker.start_parent(tracker.experiment("univtac"), name,
                               {"method": {"name": "act", "preset": "tiny"},
                                "sim": {"name": "pybullet"}},
                               {"method": "act", "variant": "default", "sim": "pybullet"})
    tracker.log_path(run, act_dir / f"{TASK}.pt", "models")
    tracker.register_model(run, f"models/{TASK}.pt",
                           registered_model_name("act", "default", TASK), {"task": TASK})
    tracker.client.set_terminated(run, "FINISHED")
    return run


@pytest.mark.parametrize("form", ["runs", "registry", "latest", "alias"])
def test_the_model_is_found_by_run_by_registry_version_and_by_tags(act_dir, tmp_path, form):
    store = f"sqlite:///{tmp_path}/mlflow.db"
    tracker = Tracker(store, tmp_path)
    first = logged_act_run(tracker, act_dir, "act-1")
    second = logged_act_run(tracker, act_dir, "act-2")
    name = "act.default.{task}"  # {task}: each task its own registered model
    if form == "alias":
        tracker.client.set_registered_model_alias(registered_model_name("act", "default",
                                                                        TASK), "frozen", "1")
    model = {"runs": f"runs:/{first}", "registry": f"models:/{name}/1",
             "latest": "latest:method=act", "alias": f"models:/{name}@frozen"}[form]
    cfg = compose(["method=reference", "base=policy", f"base.model='{model}'",
                       f"tasks=[{TASK}]", f"output_dir={tmp_path}"])
    plan = prepare_base(plan_run(cfg), store, tmp_path / "bases")
    entry = plan.worker.base_config["resolved"][TASK]
    assert entry["run_id"] == (second if form == "latest" else first)
    assert entry["method"] == "act" and entry["method_config"] == {"preset": "tiny"}
    assert (Path(entry["model_dir"]) / f"{TASK}.pt").read_bytes() == \
        (act_dir / f"{TASK}.pt").read_bytes()


@pytest.mark.parametrize("model,message", [
    ("models:/act.default.{task}/9", "registered model 'act.default.lift_can' for task "
                                     "'lift_can' not found"),
    ("models:/act.default.{task}", "is not models:/NAME/VERSION"),
    ("latest:method=tactile_vla", "no finished run matches"),
    ("", "base=policy needs base.model"),
])
def test_a_bad_model_reference_is_refused_naming_the_forms(act_dir, tmp_path, model, message):
    store = f"sqlite:///{tmp_path}/mlflow.db"
    logged_act_run(Tracker(store, tmp_path), act_dir, "act-1")
    cfg = compose(["method=reference", "base=policy", f"base.model='{model}'",
                       f"tasks=[{TASK}]", f"output_dir={tmp_path}"])
    with pytest.raises(ConfigError, match=message.replace("(", r"\(")):
        prepare_base(plan_run(cfg), store, tmp_path / "bases")


@pytest.mark.slow
def test_a_trained_act_registers_its_models_and_stands_as_the_base_of_a_run(tmp_path):
    """`harness run method=act` registers each task's model; `base=policy` finds it by
    tags, and the reference over that base (it passes the base's chunk on) runs exactly
    ACT's own episodes."""
    import json

    from mlflow.tracking import MlflowClient

    from tests.harness_cli import harness

    out, common = tmp_path / "out", ["videos=0", f"tasks=[{TASK}]", "episodes=3",
                                     "executor=serial", "progress_bar=false"]
    res = harness("run", "method=act", "method.demos=2", "method.steps=3", *common,
                  f"output_dir={out}", "run_name=act", cwd=tmp_path)
    assert res.returncode == 0, res.stderr[-3000:]
    client = MlflowClient(f"sqlite:///{out}/mlflow.db")
    name = registered_model_name("act", "demos=2,steps=3", TASK)
    assert name == "act.demos-2-steps-3.lift_can"
    [version] = client.search_model_versions(f"name = '{name}'")
    assert version.tags["task"] == TASK and version.tags["method"] == "act"
    assert {"sim", "seed", "commit", "variant"} <= set(version.tags)
    res = harness("run", "method=reference", "base=policy",
                  "base.model='latest:method=act'", *common,
                  f"output_dir={out}", "run_name=over_act", cwd=tmp_path)
    assert res.returncode == 0, res.stderr[-3000:]

    def episodes(run: str) -> list:
        return [(r["index"], r["success"], r["steps"], r["stop_reason"]) for r in
                map(json.loads, (out / run / "journal.jsonl").read_text().splitlines())]
    assert episodes("over_act") == episodes("act")
    summary = json.loads((out / "over_act" / "summary.json").read_text())
    assert summary["base"] == "policy"


@pytest.mark.parametrize("protocol", ["http", "openpi"])
def test_a_served_frozen_act_runs_the_in_process_episodes(sim, act_dir, protocol):
    """`harness serve-base base=policy`: the frozen ACT behind either protocol, the client
    sending the scene estimate and m, gives the in-process episodes bit for bit."""
    from harness.bases.openpi.client import OpenpiBase
    from harness.bases.remote.client import RemoteBase
    from harness.bases.remote.server import BaseService
    from harness.runtime.episode.rollout import run_episode
    from tests.test_remote_base import Recorder, outcome

    config = {"model": "runs:/local", "resolved": act_base(act_dir).policy_settings.resolved}
    service = BaseService("pybullet", 20.0, "nominal", base="policy", base_config=config)
    if protocol == "http":
        from tests.served_base import Served

        served = Served(service)
        client = RemoteBase(url=f"http://127.0.0.1:{served.port}", scene=True, touch=["m"])
        stop = served.close
    else:
        import threading

        from harness.bases.openpi.server import make_server

        server = make_server(service, "127.0.0.1", 0)
        threading.Thread(target=server.serve_forever, daemon=True).start()
        client = OpenpiBase(url=f"ws://127.0.0.1:{server.socket.getsockname()[1]}",
                            scene=True, touch=["m"])
        stop = server.shutdown
    try:
        task = TASKS.get(TASK)()
        here, there = Recorder(), Recorder()
        a = run_episode(sim, task, here, act_base(act_dir), SEED)
        b = run_episode(sim, task, there, client, SEED)
    finally:
        client.close()
        stop()
        service.shutdown()
    assert outcome(b) == outcome(a), b.error
    assert len(there.chunks) == len(here.chunks) > 0
    assert all(np.array_equal(x, y) for x, y in zip(here.chunks, there.chunks))
