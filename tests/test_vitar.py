"""ViTaR's supervision, learning and determinism (methods/vitar/)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import torch

from harness.runtime.episode.branches import Branch, BranchGroup, Decision
from methods.vitar import diagnostics
from methods.vitar.dictionary import (
    chunk_motion,
    random_dictionary,
    safety_bounds,
    structured_dictionary,
)
from methods.vitar.settings import ScoreConfig, ViTaRConfig
from methods.vitar.targets import alpha_target, group_targets, ordinal_ranks, scores
from methods.vitar.train import evidence, task_data, train_egm, train_ram

W = ScoreConfig()  # success 1, progress .5, unsafe -.5, retention .2, restoration .1
BOUNDS = safety_bounds()


def branch(choice, success=False, progress=0.0, unsafe=False, retention=1.0, err=0.0,
           match=True) -> Branch:
    return Branch(choice, success, progress, unsafe, "x", 10, retention, err, match)


def decision(m0: float = 0.0) -> Decision:
    m = [0.0] * 21
    m[0] = m0
    scene = [0.5, 0.0, 0.03, 0.0, 0.0, 0.0, 1.0, 0.05]  # the can's pose and diameter
    return Decision(3, 100, m, [0.0] * 45, [0.5, 0.0, 0.1, 0, 0, 0, 1, 0.02, 0.02],
                    [[0.0] * 6 + [0.02]] * 8, 0.02, scene=scene)


def group(branches, m0: float = 0.0, index: int = 0) -> BranchGroup:
    return BranchGroup("lift_can", index, index, decision(m0), branches)


def test_scores_are_the_weighted_features():
    g = group([branch(0, progress=0.4), branch(1, success=True, progress=1.0),
               branch(2, unsafe=True, progress=0.2, retention=0.5)])
    # base: .5*.4 + .2*1 + .1 = .5; r1: 1 + .5 + .2 + .1 = 1.8; r2: .1 - .5 + .1 + .1 = -.2
    np.testing.assert_allclose(scores(g, W, 1e-4), [0.5, 1.8, -0.2])


def test_labels_pairs_and_weights_by_hand():
    g = group([branch(0, progress=0.4),                        # q = 0.50
               branch(1, success=True, progress=1.0),          # q = 1.80  positive
               branch(2, progress=0.46),                       # q = 0.53  neutral
               branch(3, unsafe=True, progress=0.2, retention=0.5),  # q = -0.2 negative
               branch(4, success=True, progress=1.0, err=0.1)])  # restore failed: q = 1.70
    t = group_targets(g, W, tolerance=1e-4)
    np.testing.assert_allclose(t.dq, [0.0, 1.3, 0.03, -0.7, 1.2])
    assert t.label.tolist() == [0, 1, 0, -1, 1]
    assert t.kappa.tolist() == [1.0, 1.0, 1.0, 1.0, 0.25]
    pairs = {(hi, lo): w for hi, lo, w in t.pairs}
    assert set(pairs) == {(1, 0), (4, 0), (0, 3), (1, 2), (4, 2)}  # neutral vs base: none
    assert pairs[(1, 0)] == pytest.approx(1.3)
    assert pairs[(4, 0)] == pytest.approx(1.2 * 0.25)
    assert pairs[(0, 3)] == pytest.approx(0.7)
    assert pairs[(1, 2)] == pytest.approx(1.27)
    assert pairs[(4, 2)] == pytest.approx(1.17 * 0.25)
    assert t.adaptable and t.target == 1  # the best positive by dq


def test_gap_below_delta_is_lifted_to_delta_and_variants_drop_weights():
    # q: base .3, r1 .36 (positive, dq .06), r2 .34 (neutral): the r1 > r2 gap .02 -> delta
    g = group([branch(0), branch(1, progress=0.12), branch(2, progress=0.08)])
    t = group_targets(g, W, 1e-4)
    assert [(hi, lo) for hi, lo, _ in t.pairs] == [(1, 0), (1, 2)]
    assert [w for *_, w in t.pairs] == [pytest.approx(0.06), pytest.approx(0.05)]
    assert [w for *_, w in group_targets(g, W, 1e-4, gap_weight=False).pairs] == [1.0, 1.0]
    # a positive whose restoration check failed: downweighted, or dropped when strict
    failed = group([branch(0), branch(1, progress=0.4, err=1.0)])  # q .4 vs .3
    assert group_targets(failed, W, 1e-4).pairs == [(1, 0, pytest.approx(0.1 * 0.25))]
    assert group_targets(failed, W, 1e-4, restoration="strict_pass").pairs == []
    assert group_targets(failed, W, 1e-4, restoration="none").pairs == [
        (1, 0, pytest.approx(0.1))]


def test_no_positive_means_base_target_and_not_adaptable():
    t = group_targets(group([branch(0, progress=0.5), branch(1, progress=0.5)]), W, 1e-4)
    assert not t.adaptable and t.target == 0 and t.pairs == []


def test_ranks_and_gain_target():
    np.testing.assert_allclose(ordinal_ranks(np.array([0.3, -1.0, 2.0])), [0.5, 0.0, 1.0])
    assert alpha_target(0, np.ones(3), np.ones(3), 0.5, 0.15) == 0.0
    assert alpha_target(2, np.array([0, .5, 1.0]), np.array([0, 1.0, .5]), 0.5, 0.15) == 0.75
    assert alpha_target(1, np.zeros(3), np.zeros(3), 0.5, 0.15) == 0.15  # floor tau_a


def test_dictionary_keeps_predominant_signed_coordinates_at_the_shared_bound():
    chunk = np.zeros((4, 7))
    chunk[:, 2] = 0.01  # lifting
    chunk[:, 6] = [0.03, 0.025, 0.02, 0.02]  # closing from 0.039
    motion = chunk_motion(chunk, 0.039)
    np.testing.assert_allclose(motion[:, 6], [-0.009, -0.005, -0.005, 0.0])
    d, names = structured_dictionary([motion], 2, 0.25, BOUNDS)
    assert names == ["+dz", "-gripper"]
    np.testing.assert_allclose(d[0], [0, 0, 0.0075, 0, 0, 0, 0])
    np.testing.assert_allclose(d[1], [0, 0, 0, 0, 0, 0, -0.005])
    r, _ = random_dictionary(2, 0.25, BOUNDS, seed=3)
    np.testing.assert_allclose(np.linalg.norm(r / BOUNDS, axis=1), 0.25)  # matched norm


def planted_groups(n: int) -> list[BranchGroup]:
    """Residual 1 helps exactly when m[0] > 0 (say, shear on the left pad); residual 2
    always hurts; residual 3 is neutral."""
    rng = np.random.default_rng(0)
    out = []
    for i in range(n):
        m0 = float(rng.choice([-1.0, 1.0]) * rng.uniform(0.5, 1.5))
        helps = m0 > 0
        out.append(group([branch(0, progress=0.5), branch(1, success=helps, progress=1.0 if
                          helps else 0.5), branch(2, unsafe=True), branch(3, progress=0.5)],
                         m0, index=i))
    return out


def test_egm_learns_a_planted_preference_and_ram_selects_it():
    cfg = ViTaRConfig(train=ViTaRConfig().train.__class__(epochs=150))
    residuals = np.eye(7)[[2, 6, 0]] * 0.25 * BOUNDS
    train, held = planted_groups(60), planted_groups(80)[60:]
    data = task_data(train, residuals, BOUNDS, cfg)
    egm, curve = train_egm(data, cfg)
    assert curve[-1] < 0.5 * curve[0]
    held_data = task_data(held, residuals, BOUNDS, cfg)
    ev = evidence(egm, held_data.x, held_data.candidates)
    pb, bn = diagnostics.ordering_accuracy(ev.effects, held_data.targets)
    assert pb >= 0.9 and bn >= 0.9
    labels = np.array([int(t.adaptable) for t in held_data.targets])
    assert diagnostics.fpr_at_recall(ev.gate, labels) <= 0.2
    ram = train_ram(data, evidence(egm, data.x, data.candidates), cfg)
    from methods.vitar.train import selector_input

    with torch.no_grad():
        logits = ram.selector(selector_input(held_data.x, held_data.candidates, ev, "full"))
    choices = logits.argmax(dim=1).numpy()
    assert diagnostics.top1_agreement(choices, held_data.targets) >= 0.9
    base_when_no_help = [c == 0 for c, t in zip(choices, held_data.targets) if not t.adaptable]
    assert np.mean(base_when_no_help) >= 0.9


def test_retraining_with_the_same_seed_gives_identical_models():
    cfg = ViTaRConfig(train=ViTaRConfig().train.__class__(epochs=20))
    residuals = np.eye(7)[[2, 6, 0]] * 0.25 * BOUNDS
    data = task_data(planted_groups(30), residuals, BOUNDS, cfg)
    runs = []
    for _ in range(2):
        egm, _ = train_egm(data, cfg)
        ram = train_ram(data, evidence(egm, data.x, data.candidates), cfg)
        runs.append([egm.state_dict(), ram.selector.state_dict(), ram.scale.state_dict()])
    for a, b in zip(*runs):
        for key in a:
            assert torch.equal(a[key], b[key]), key


def test_bad_switches_are_refused_with_the_valid_values():
    with pytest.raises(ValueError, match="ram 'best'.*two_stage"):
        ViTaRConfig(ram="best")
    with pytest.raises(ValueError, match="unknown vitar setting.*'colour'"):
        ViTaRConfig.from_dict({"colour": 1})
    with pytest.raises(ValueError, match="unknown vitar train setting.*'lr2'"):
        ViTaRConfig.from_dict({"train": {"lr2": 1}})


def test_every_ablation_is_a_valid_config_and_names_are_checked():
    from harness.commandline.compose import compose
    from methods.vitar.commands.ablations import ABLATIONS, parse
    from methods.vitar.method import ViTaR

    seen = set()
    for name, overrides in ABLATIONS.items():
        cfg = compose(["method=vitar", *overrides])
        settings = {k: v for k, v in cfg["method"].items() if k != "name"}
        variant = ViTaR.variant_of(settings)
        assert (variant is None) == (name == "full")
        seen.add(variant)
    assert len(seen) == len(ABLATIONS)  # no two ablations are the same run
    assert parse(["names=[wo_tac]", "episodes=5"]) == (["wo_tac"], ["episodes=5"], None)
    with pytest.raises(ValueError, match="unknown ablation"):
        parse(["names=[wo_touch]"])


def test_ablation_tables_again_refuse_a_missing_source_and_extra_overrides(tmp_path):
    from harness.commandline.compose import UsageError
    from methods.vitar.commands.ablations import run_ablations

    with pytest.raises(UsageError, match="no such file"):
        run_ablations([f"from={tmp_path / 'ablations.json'}"])
    with pytest.raises(UsageError, match=r"only publish= beside it, got \['episodes=3'\]"):
        run_ablations([f"from={tmp_path / 'ablations.json'}", "episodes=3"])
    with pytest.raises(UsageError, match="only publish="):
        run_ablations(["episodes=3", f"from={tmp_path}"])


def test_egm_loss_matches_the_weighted_bradley_terry_formula_by_hand():
    from methods.vitar.train import egm_loss

    g = group([branch(0, progress=0.4), branch(1, success=True, progress=1.0),
               branch(2, unsafe=True, progress=0.2, retention=0.5)])  # q .5, 1.8, -.2
    data = task_data([g], np.eye(7)[[2, 6]] * 0.25 * BOUNDS, BOUNDS, ViTaRConfig())

    class Fixed(torch.nn.Module):
        def forward(self, x, candidates):
            return torch.tensor([[0.2, 1.0, -0.5]]), torch.tensor([0.3])

    loss = float(egm_loss(Fixed(), data, torch.tensor([0]), ViTaRConfig()))
    # pairs: (1 > 0) weight 1.3, (0 > 2) weight 0.7; adaptable -> BCE target 1
    rank = (1.3 * -np.log(1 / (1 + np.exp(-(1.0 - 0.2))))
            + 0.7 * -np.log(1 / (1 + np.exp(-(0.2 + 0.5))))) / 2
    adapt = -np.log(1 / (1 + np.exp(-0.3)))
    assert loss == pytest.approx(rank + adapt, rel=1e-6)
    raw = float(egm_loss(Fixed(), data, torch.tensor([0]),
                         ViTaRConfig(egm_loss="raw_score")))
    mse = np.mean((np.array([0.2, 1.0, -0.5]) - np.array([0.5, 1.8, -0.2])) ** 2)
    assert raw == pytest.approx(mse + adapt, rel=1e-6)


def test_dictionary_keeps_both_signs_of_a_coordinate_the_base_moves_both_ways():
    left, right = np.zeros((4, 7)), np.zeros((4, 7))
    left[:, 1], right[:, 1] = -0.01, 0.01  # carried to either side, episode by episode
    left[:, 2] = right[:, 2] = 0.004  # and lifted a little
    d, names = structured_dictionary([chunk_motion(left, 0.0), chunk_motion(right, 0.0)], 3,
                                     0.25, BOUNDS)
    assert names == ["+dy", "-dy", "+dz"]  # the mean dy is 0, its signed parts are not
    np.testing.assert_allclose(d[1], [0, -0.0075, 0, 0, 0, 0, 0])


def test_residual_scales_add_a_scaled_copy_of_every_direction_and_are_checked():
    from methods.vitar.dictionary import at_scales

    d = np.eye(7)[[0, 6]] * 0.25 * BOUNDS
    rows, names = at_scales(d, ["+dx", "-gripper"], (1.0, 0.25))
    assert names == ["+dx", "-gripper", "+dxx0.25", "-gripperx0.25"]
    np.testing.assert_allclose(rows[2:], d * 0.25)
    assert at_scales(d, ["+dx", "-gripper"], (1.0,))[1] == ["+dx", "-gripper"]
    assert ViTaRConfig.from_dict({"residual_scales": [1.0, 0.25]}).residual_scales == (1.0, 0.25)
    for bad in ([], [0.0], [1.0, 1.0], [1.5]):
        with pytest.raises(ValueError, match="residual_scales"):
            ViTaRConfig(residual_scales=tuple(bad))


def test_oracle_counts_fixable_base_failures_and_breakage_by_hand():
    groups = [group([branch(0), branch(1, success=True), branch(2)], index=0),  # fixed
              group([branch(0), branch(1), branch(2)], index=1),  # no fix
              group([branch(0, success=True), branch(1, success=True), branch(2)], index=2)]
    o = diagnostics.oracle(groups)
    assert o["base_failures"] == 2 and o["fixable_share"] == 0.5
    assert o["base_success"] == pytest.approx(1 / 3)
    assert o["oracle_success"] == pytest.approx(2 / 3)
    assert o["breakage"] == 0.5  # of the two residual branches where the base succeeds
    assert diagnostics.oracle(groups[2:])["fixable_share"] is None  # nothing to fix
    # per kind of event: the fix lies at a grasp, the shear point only costs
    kinds = [replace(g, decision=replace(g.decision, event=e))
             for g, e in zip(groups, ("grasp", "shear", "shear"))]
    by = diagnostics.oracle_by_event(kinds)
    assert by["grasp"]["fixable_share"] == 1.0 and by["shear"]["fixable_share"] == 0.0
    assert by["shear"]["breakage"] == 0.5 and by["grasp"]["breakage"] is None
    # a selector choosing the fix in group 0, a dud in group 1 and breaking group 2
    c = diagnostics.chosen(groups, np.array([1, 2, 2]))
    assert c == {"chosen_success": pytest.approx(1 / 3), "chosen_fixes": 0.5,
                 "chosen_breaks": 1.0}
    assert diagnostics.chosen(groups, np.zeros(3))["chosen_success"] == pytest.approx(1 / 3)


def test_branch_settings_are_checked_with_the_bad_value():
    for bad, needle in (({"groups": 0}, "branches.groups"),
                        ({"held_out_groups": -5}, "held_out_groups"),
                        ({"decision_rule": "sometimes"}, "contact_events"),
                        ({"decision_rule": "touching", "decisions_per_episode": 3},
                         "one decision")):
        with pytest.raises(ValueError, match=needle):
            ViTaRConfig.from_dict({"branches": bad})


def _collect_with(workers: int, wanted: int, tmp_path) -> tuple[list[int], list[int], list[int]]:
    """ViTaR's group collection over fake rollouts (rollout r gives (5r + 3) mod 4 of its
    3 decision points), on a context running `workers` jobs at once: the groups' indices,
    the seeds recorded, and the size of each batch handed to the executor."""
    from types import SimpleNamespace

    from harness.runtime.episode.method_api import TrainContext
    from methods.vitar.method import ViTaR

    method = ViTaR(branches={"decisions_per_episode": 3})
    batches: list[int] = []

    def run(jobs):
        jobs = list(jobs)
        batches.append(len(jobs))
        for j in reversed(jobs):  # results in any order
            s = j.spec
            yield {"groups": [SimpleNamespace(index=s.index * s.decisions + k)
                              for k in range((5 * s.index + 3) % 4)],
                   "sim_steps": 10, "restores": 2}

    ctx = TrainContext(sim="pybullet", engine={}, control_hz=20.0, rollout={},
                       tasks=("lift_can",), seed=0, work_dir=tmp_path, cache_dir=tmp_path,
                       run=run, workers=workers)
    seeds: list[int] = []
    spent = {"sim_steps": 0, "restores": 0}
    groups = method._collect("lift_can", ctx, np.zeros((2, 7)), 0, wanted, seeds, spent)
    # the cost counts every rollout run, those run ahead and unused too
    assert spent == {"sim_steps": 10 * sum(batches), "restores": 2 * sum(batches)}
    return [g.index for g in groups], seeds, batches


@pytest.mark.parametrize("wanted", [1, 7, 20])
def test_idle_workers_run_rollouts_ahead_without_changing_the_groups(wanted, tmp_path):
    one = _collect_with(1, wanted, tmp_path)
    for workers in (2, 3):
        groups, seeds, batches = _collect_with(workers, wanted, tmp_path)
        assert (groups, seeds) == one[:2]  # the same groups, the same seeds recorded
        assert len(batches) <= len(one[2]) and all(n % workers == 0 for n in batches)
