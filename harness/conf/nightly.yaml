# `harness nightly`: every method in every simulator on the nightly suite, each compared
# with its last accepted run. An entry is a name (the report's), the method, its episodes
# per task (null: the suite's 20) and the overrides that make its training nightly-sized.
suite: nightly
sims: [pybullet, maniskill, robosuite]
entries:
  reference: {method: reference, episodes: null, overrides: []}
  expert: {method: expert, episodes: 5, overrides: []}
  vitar:
    method: vitar
    episodes: 5
    overrides: [method.training_episodes=3, method.branches.groups=6,
                method.branches.held_out_groups=2, method.train.epochs=30]
  act: {method: act, episodes: 5, overrides: [method.demos=4, method.steps=40]}
  act_tactile:
    method: act
    episodes: 5
    overrides: [method.tactile=true, method.demos=4, method.steps=40]
  tactile_vla: {method: tactile_vla, episodes: 5, overrides: [method.demos=4, method.steps=40]}
  ppo_option: {method: ppo_option, episodes: 5, overrides: [method.budget_steps=400]}
  sac_residual: {method: sac_residual, episodes: 5, overrides: [method.budget_steps=400]}
