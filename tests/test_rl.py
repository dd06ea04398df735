"""The direct-RL baselines (methods/rl/): the environment against both checkers and against
the rollout it mirrors, rewards by construction, the action mappings' bounds, the decision
schedule, the budget rule, and reproducible training. On PyBullet, lift_can."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gymnasium_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from harness.bases.scripted import ScriptedReference
from harness.kernel.catalog import METHODS
from harness.runtime.episode.method_api import TrainContext
from harness.runtime.episode.rollout import run_episode
from harness.runtime.episode.simulator import make_sim
from harness.runtime.execution import executors
from harness.runtime.execution.worker import WorkerSpec
from harness.tactile.descriptors import M_NAMES
from harness.tasks import TASKS
from methods.reference import FrozenReference
from methods.rl.env import DecisionEnv, reward_of
from methods.rl.interface import (
    DecisionSchedule,
    OptionActions,
    ResidualActions,
    residual_limit,
)
from methods.rl.settings import PPOOptionConfig, SACResidualConfig, budget_rule
from methods.vitar.dictionary import safety_bounds
from methods.vitar.settings import ViTaRConfig

TASK = "lift_can"
VITAR = ViTaRConfig()
BOUNDS = safety_bounds()
RESIDUALS = np.eye(7)[:6] * VITAR.residual_fraction * BOUNDS  # a dictionary's shape
# training seeds on which the reference succeeds / drops the can (PyBullet, lift_can)
SUCCEEDS, DROPS = 0, 1


@pytest.fixture(scope="module")
def sim():
    s = make_sim("pybullet")
    yield s
    s.close()


def env_with(sim, actions, decides_at=None) -> DecisionEnv:
    return DecisionEnv(sim, TASKS.get(TASK)(), ScriptedReference(), actions, VITAR, BOUNDS,
                       range(100, 200), decides_at=decides_at)


def context(where, seed: int = 0) -> TrainContext:
    spec = WorkerSpec(sim="pybullet", method=None)
    return TrainContext(sim="pybullet", engine={}, control_hz=20.0, rollout={}, tasks=(TASK,),
                        seed=seed, work_dir=where / "train", cache_dir=where / "cache",
                        run=lambda jobs: executors.run("serial", spec, jobs))


def trained(name: str, where, **settings) -> tuple[object, dict]:
    """`name` trained on a tiny budget (a 2-episode dictionary): (method, its settings)."""
    cls = METHODS.get(name)
    settings = {**cls.smoke_settings, **settings}
    method = cls(**settings)
    return method, {**settings, **method.learn(context(where))}


# ---------------------------------------------------------------------- the environment
@pytest.mark.parametrize("actions", [OptionActions(RESIDUALS),
                                     ResidualActions(residual_limit(VITAR, BOUNDS))],
                         ids=["ppo_option", "sac_residual"])
def test_the_env_passes_gymnasium_and_sb3_checkers(sim, actions):
    env = env_with(sim, actions)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        gymnasium_check_env(env, skip_render_check=True)
        sb3_check_env(env)
    assert not caught, [str(w.message) for w in caught]


@pytest.mark.parametrize("start,reason,reward", [(SUCCEEDS, "success", 1.0),
                                                 (DROPS, "dropped", -0.5)])
def test_the_base_at_every_decision_is_the_reference_episode(sim, start, reason, reward):
    """Choosing the base everywhere replays the reference's own episode, step for step;
    the reward is +1 for its success and -penalty for its early stop, 0 on the way."""
    ref = run_episode(sim, TASKS.get(TASK)(), FrozenReference(), ScriptedReference(), start)
    env = env_with(sim, OptionActions(RESIDUALS))
    x, info = env.reset(options={"start": start})
    assert info == {"start": start, "decided": True} and x in env.observation_space
    rewards, done, steps = [], False, 0
    while not done:
        x, r, done, truncated, info = env.step(0)
        rewards.append(r)
        steps += info["sim_steps"]
        assert not truncated
    assert (info["stop_reason"], info["is_success"]) == (ref.stop_reason, ref.success) == \
        (reason, reason == "success")
    assert env.sim_steps == ref.steps  # the reset's steps to the first decision included
    assert rewards[:-1] == [0.0] * (len(rewards) - 1) and rewards[-1] == reward
    assert env.episodes[-1]["return"] == reward


def test_rewards_by_construction():
    assert reward_of("success", 0.5) == 1.0
    assert reward_of("horizon", 0.5) == 0.0
    for unsafe in ("dropped", "slip", "press", "invalid_action"):
        assert reward_of(unsafe, 0.5) == -0.5 and reward_of(unsafe, 2.0) == -2.0


def test_an_episode_without_a_decision_point_is_one_transition(sim):
    ref = run_episode(sim, TASKS.get(TASK)(), FrozenReference(), ScriptedReference(), SUCCEEDS)
    env = env_with(sim, OptionActions(RESIDUALS), decides_at=())  # decides at no event
    x, info = env.reset(options={"start": SUCCEEDS})
    assert not info["decided"] and x in env.observation_space
    assert env.sim_steps == ref.steps  # the whole episode ran in reset
    x, r, terminated, truncated, info = env.step(3)  # the action has nothing to act on
    assert (terminated, truncated, r) == (True, False, 1.0)
    assert not info["decided"] and info["sim_steps"] == 0 and info["stop_reason"] == "success"


def test_step_needs_a_running_episode_and_starts_are_training_seeds(sim):
    env = env_with(sim, OptionActions(RESIDUALS))
    with pytest.raises(RuntimeError, match="reset"):
        env.step(0)
    with pytest.raises(ValueError, match="training seeds only.*1000000"):
        env.reset(options={"start": 1_000_000})
    with pytest.raises(ValueError, match="evaluation seeds"):
        DecisionEnv(sim, TASKS.get(TASK)(), ScriptedReference(), OptionActions(RESIDUALS),
                    VITAR, BOUNDS, [5, 1_000_003])


# ---------------------------------------------------------------------- the interface
def test_sac_residuals_never_exceed_vitars_bound_and_zero_is_the_base():
    limit = residual_limit(VITAR, BOUNDS)
    np.testing.assert_allclose(limit, VITAR.residual_fraction * BOUNDS)  # ViTaR's size
    actions = ResidualActions(limit)
    rng = np.random.default_rng(0)
    for a in rng.uniform(-5, 5, size=(200, 7)):  # also far outside the box
        assert np.all(np.abs(actions.residual(a)) <= limit + 1e-15)
    np.testing.assert_allclose(actions.residual(np.ones(7)), limit)
    chunk = rng.normal(size=(8, 7))
    assert np.array_equal(chunk + actions.residual(np.zeros(7, dtype=np.float32)), chunk)
    with pytest.raises(ValueError, match="7 finite"):
        actions.residual([np.nan] * 7)


def test_ppo_options_are_the_base_or_a_dictionary_entry():
    actions = OptionActions(RESIDUALS)
    assert actions.space.n == 1 + len(RESIDUALS)
    assert actions.residual(0) is None
    for k in range(1, 7):
        np.testing.assert_array_equal(actions.residual(np.int64(k)), RESIDUALS[k - 1])
    with pytest.raises(ValueError, match=r"0 \(base\) .. 6"):
        actions.residual(7)


def test_the_schedule_decides_at_events_and_holds_a_residual_for_one_chunk():
    """ViTaR.act's timing: an event decides only when no residual is in force; a residual
    lasts intervention_chunks x chunk_size actions; the detector sees every observation."""
    active = [M_NAMES.index(f"{pad}/active") for pad in ("left", "right")]
    touch = np.zeros(len(M_NAMES))
    touch[active] = 0.5
    schedule = DecisionSchedule(TASK, VITAR, decides_at=("grasp", "touch_onset",
                                                         "touch_loss"))
    base, delta, off = np.zeros((8, 7)), np.full(7, 0.01), np.zeros(len(M_NAMES))
    dues, applied = [], []
    # grasp at the hand-over; touch onset at 5 (inside the residual: not a decision);
    # touch loss at 12 (none in force: a decision)
    for m in [off] * 5 + [touch] * 7 + [off]:
        dues.append(schedule.due(m))
        if dues[-1]:
            schedule.start(delta, chunk_size=8)
        applied.append(bool(schedule.apply(base).any()))
    assert dues == [True] + [False] * 11 + [True]
    assert applied == [True] * 8 + [False] * 4 + [True]
    loss = DecisionSchedule(TASK, VITAR, decides_at=("touch_loss",))
    assert not loss.due(touch)  # the hand-over's grasp is not one of its kinds
    assert [loss.due(touch) for _ in range(3)] + [loss.due(np.zeros(len(M_NAMES)))] == \
        [False, False, False, True]


# ---------------------------------------------------------------------- settings, budget
def test_the_budget_rule_by_hand():
    # (40 + 20 groups) x (1 + 6) branches x min(31 chunks x 8 steps, 14.45)
    assert budget_rule(VITAR, 6, 8, 14.45) == int(np.ceil(60 * 7 * 14.45)) == 6069
    assert budget_rule(VITAR, 6, 8, 1000.0) == 60 * 7 * 31 * 8  # capped at ViTaR's branch
    small = ViTaRConfig.from_dict({"branches": {"groups": 10, "held_out_groups": 0,
                                                "continuation_chunks": 2}})
    assert budget_rule(small, 3, 8, 50.0) == 10 * 4 * 24


def test_settings_are_checked_and_name_the_bad_value():
    cfg = PPOOptionConfig.from_dict({"vitar": {"residual_fraction": 0.5}})
    assert cfg.vitar.residual_fraction == 0.5 and cfg.to_dict()["vitar"]["residual_fraction"] == .5
    with pytest.raises(ValueError, match="budget_steps must be >= 0.*-1"):
        PPOOptionConfig(budget_steps=-1)
    with pytest.raises(ValueError, match="valid:.*n_steps"):
        PPOOptionConfig.from_dict({"nsteps": 4})
    with pytest.raises(ValueError, match="unknown vitar setting"):
        SACResidualConfig.from_dict({"vitar": {"fraction": 0.5}})
    with pytest.raises(ValueError, match="ent_coef.*'x'"):
        SACResidualConfig(ent_coef="x")
    assert SACResidualConfig(ent_coef="0.05").sb3_ent_coef() == 0.05


# ---------------------------------------------------------------------- training
def _parameters(method, settings, task=TASK) -> dict:
    built = type(method)(**settings)
    model, *_ = built.loaded(task)
    return {k: v.clone() for k, v in model.policy.state_dict().items()}


@pytest.mark.parametrize("name", ["ppo_option", "sac_residual"])
def test_the_same_seed_gives_the_same_model(name, tmp_path):
    runs = [trained(name, tmp_path / f"run{i}", seed=seed) for i, seed in enumerate((0, 0, 1))]
    (m0, s0), (m1, s1), (m2, s2) = runs
    a, b, c = (_parameters(m, s) for m, s in runs)
    assert all(np.array_equal(a[k].numpy(), b[k].numpy()) for k in a)
    assert any(not np.array_equal(a[k].numpy(), c[k].numpy()) for k in a)  # seed 1 differs
    report = m0.report[TASK]
    wall = "train_seconds"  # a wall time, not a property of the model
    assert {k: v for k, v in report.items() if k != wall} == \
        {k: v for k, v in m1.report[TASK].items() if k != wall}
    # the budget is spent and then learning stops, at the first decision after it
    assert 60 <= report["sim_steps"] < 60 + TASKS.get(TASK).horizon
    assert report["rule_steps"] == budget_rule(VITAR, 6, 8, report["base_episode_steps"])


def test_the_untrained_sac_is_the_reference(sim, tmp_path):
    """Its mean action is zero everywhere: deployed untrained, it runs the reference's
    episode, on evaluation starts."""
    method, settings = trained("sac_residual", tmp_path, budget_steps=0)
    for seed in (1_000_000, 1_000_001):
        ref = run_episode(sim, TASKS.get(TASK)(), FrozenReference(), ScriptedReference(), seed)
        sac = run_episode(sim, TASKS.get(TASK)(), METHODS.get("sac_residual")(**settings),
                          ScriptedReference(), seed)
        assert sac.error is None, sac.error
        assert (sac.success, sac.stop_reason, sac.steps, sac.progress, sac.max_slip_m) == \
            (ref.success, ref.stop_reason, ref.steps, ref.progress, ref.max_slip_m)
    model, *_ = METHODS.get("sac_residual")(**settings).loaded(TASK)
    x = np.random.default_rng(0).normal(size=(5, model.observation_space.shape[0]))
    assert np.array_equal(model.predict(x.astype(np.float32), deterministic=True)[0],
                          np.zeros((5, 7), dtype=np.float32))


def test_the_dictionary_is_vitars(tmp_path):
    import json

    from methods.vitar.method import ViTaR

    _, settings = trained("ppo_option", tmp_path, budget_steps=0)
    saved = json.loads((tmp_path / "train" / f"{TASK}.json").read_text())
    vitar = ViTaR(training_episodes=2)
    residuals, names = vitar._dictionary(TASK, context(tmp_path), BOUNDS)
    assert saved["names"] == names and np.array_equal(np.array(saved["residuals"]), residuals)
