# `harness nightly`: every entry in every simulator on every task of every suite, each
# compared with its last accepted run (harness/commands/nightly.py).
suites: [univtac, physical]
sims: [pybullet, maniskill, robosuite]
# What a night must find, and with what power (harness/pipeline/nightly_plan.py): the
# `power` entries get the episodes for it. churn: the share of episodes whose outcome flips
# either way when the code changes without changing the rate. Measured for the reference:
# 0-14% per task under a 1e-3 rad change of the start posture, 28% on one task
# (docs/changes/ik_change); 10% covers all but that one.
gate:
  drop_task: 0.15
  drop_pooled: 0.05
  power: 0.8
  churn: 0.10
  budget_minutes: 20
# The 20 minutes do not hold 15 points in every simulator (docs/design.md has the
# figures): the two other simulators' reference and expert look for a 20-point drop.
gate_by_sim:
  maniskill: {drop_task: 0.20, drop_pooled: 0.10}
  robosuite: {drop_task: 0.20, drop_pooled: 0.10}
# An entry: the method, its episodes per task (`power`: sized by the gate; a number: fixed
# by the budget; null: the suite's), the overrides that make its training nightly-sized,
# and optionally the simulators and suites it runs in (default: all). The learned methods
# run on the univtac tasks in PyBullet: their code is the same in every simulator, each
# simulator's own code is checked by the reference and the expert there, and their
# training is the night's dearest part.
entries:
  reference: {method: reference, episodes: power}
  expert: {method: expert, episodes: power}
  vitar:
    method: vitar
    episodes: 5
    sims: [pybullet]
    suites: [univtac]
    overrides: [method.training_episodes=3, method.branches.groups=6,
                method.branches.held_out_groups=2, method.train.epochs=30]
  act:
    method: act
    episodes: 5
    sims: [pybullet]
    suites: [univtac]
    overrides: [method.demos=4, method.steps=40]
  act_tactile:
    method: act
    episodes: 5
    sims: [pybullet]
    suites: [univtac]
    overrides: [method.tactile=true, method.demos=4, method.steps=40]
  tactile_vla:
    method: tactile_vla
    episodes: 5
    sims: [pybullet]
    suites: [univtac]
    overrides: [method.demos=4, method.steps=40]
  ppo_option:
    method: ppo_option
    episodes: 5
    sims: [pybullet]
    suites: [univtac]
    overrides: [method.budget_steps=400]
  sac_residual:
    method: sac_residual
    episodes: 5
    sims: [pybullet]
    suites: [univtac]
    overrides: [method.budget_steps=400]
