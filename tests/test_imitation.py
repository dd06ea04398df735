"""The imitation baselines (methods/imitation/): inputs, chunks, learning, determinism and
ACT's temporal ensembling, on small synthetic demonstrations (the conformance test runs
them end to end on recorded ones)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from harness.runtime.episode.method_api import EpisodeInfo
from methods.imitation.features import action_chunks, tokens
from methods.imitation.method import ACT
from methods.imitation.settings import ACTConfig, TactileVLAConfig
from methods.imitation.train import train


def fake_demo(n: int, seed: int) -> dict:
    """Actions a fixed function of the proprioception: learnable, so the loss must fall."""
    rng = np.random.default_rng(seed)
    obs = {"robot0_eef_pos": rng.normal(size=(n, 3)), "robot0_eef_quat": rng.normal(size=(n, 4)),
           "robot0_gripper_qpos": rng.normal(size=(n, 2)), "object": rng.normal(size=(n, 7)),
           "tactile_m": rng.normal(size=(n, 21)), "tactile_z": rng.normal(size=(n, 45))}
    actions = np.concatenate([0.01 * obs["robot0_eef_pos"], 0.05 * obs["robot0_eef_quat"][:, :3],
                              0.02 + 0.01 * np.tanh(obs["robot0_gripper_qpos"][:, :1])], axis=1)
    return {"seed": seed, "obs": obs, "actions": actions}


def test_action_chunks_pad_with_the_last_action_and_mask_it():
    a = np.arange(3)[:, None] * np.ones((1, 7))
    chunks, mask = action_chunks(a, 4)
    assert chunks[:, :, 0].tolist() == [[0, 1, 2, 2], [1, 2, 2, 2], [2, 2, 2, 2]]
    assert mask.tolist() == [[1, 1, 1, 0], [1, 1, 0, 0], [1, 0, 0, 0]]


def test_the_tactile_token_holds_the_history_oldest_first_padded_with_the_first_step():
    d = fake_demo(3, 0)["obs"]
    t = tokens(d, TactileVLAConfig(tactile_history=2))
    touch = np.concatenate([d["tactile_m"], d["tactile_z"]], axis=1)
    np.testing.assert_array_equal(t["tactile"][0], np.concatenate([touch[0], touch[0]]))
    np.testing.assert_array_equal(t["tactile"][2], np.concatenate([touch[1], touch[2]]))
    assert set(tokens(d, ACTConfig())) == {"proprio", "object"}  # no touch without tactile
    assert tokens(d, ACTConfig(tactile=True))["tactile"].shape == (3, 66)


@pytest.mark.slow
@pytest.mark.parametrize("cfg", [ACTConfig(steps=100, dropout=0.0),
                                 TactileVLAConfig(steps=100, dropout=0.0)])
def test_training_fits_a_learnable_mapping(cfg):
    _, curves = train([fake_demo(40, 0), fake_demo(40, 1)], cfg)
    l1 = curves["l1"]  # about 0.8 (E|N(0, 1)|) for a model that predicts nothing
    assert l1[-1] < 0.8 * l1[0], l1


def test_the_same_seed_trains_the_same_model_and_another_seed_does_not():
    demos = [fake_demo(20, 0)]
    a, _ = train(demos, ACTConfig(steps=5))
    b, _ = train(demos, ACTConfig(steps=5))
    c, _ = train(demos, ACTConfig(steps=5, seed=1))
    sa, sb, sc = a.state_dict(), b.state_dict(), c.state_dict()
    assert all(torch.equal(sa[k], sb[k]) for k in sa)
    assert not all(torch.equal(sa[k], sc[k]) for k in sa)


class CountingModel(torch.nn.Module):
    """A chunk whose every action is the number of calls so far (row k: + k / 100)."""

    def __init__(self, chunk: int) -> None:
        super().__init__()
        self.calls, self.chunk = 0, chunk
        self.action_norm = torch.nn.Identity()
        self.action_norm.inverse = lambda x: x

    def forward(self, inputs, latent=None):
        self.calls += 1
        rows = self.calls + torch.arange(self.chunk, dtype=torch.float32)[:, None] / 100
        return (rows * torch.ones(1, 7))[None]


def test_temporal_ensembling_averages_every_chunk_that_covers_the_step(monkeypatch):
    m = 0.5
    method = ACT(ensemble_m=m, model_dir="unused")
    method._models["lift_can"] = CountingModel(chunk=3)
    monkeypatch.setattr("methods.imitation.method.observation_record",
                        lambda obs, spec: {k: v[0] for k, v in fake_demo(1, 0)["obs"].items()})
    method.begin_episode(EpisodeInfo("lift_can", "", 10), None)
    base = np.zeros((8, 7))

    class Obs:
        step = 0

    outs = []
    for step in range(4):
        Obs.step = step
        outs.append(method.act(Obs, base))
    # step 3: chunks made at steps 1, 2, 3 (calls 2, 3, 4) cover it, at rows 2, 1, 0
    now = np.array([2 + 0.02, 3 + 0.01, 4.0])
    w = np.exp(-m * np.arange(3))
    assert outs[3][0, 0] == pytest.approx((w * now).sum() / w.sum())
    assert outs[3][1, 0] == pytest.approx(4.01)  # the rest: the newest chunk, padded
    assert outs[3][7, 0] == pytest.approx(4.02)
    assert outs[0][0, 0] == pytest.approx(1.0)  # the first step has one chunk


def test_bad_settings_name_the_value_and_the_valid_ones():
    with pytest.raises(ValueError, match="preset 'huge' is not one of: tiny, small"):
        ACTConfig(preset="huge")
    with pytest.raises(ValueError, match="tactile must be true"):
        TactileVLAConfig(tactile=False)
    with pytest.raises(ValueError, match="unknown ACTConfig setting"):
        ACTConfig.from_dict({"chunk_size": 3})
    assert ACT.variant_of({"tactile": True}) == "tactile=True"
    assert ACT.variant_of({}) is None
