# `harness benchmark`: the comparison behind docs/results/, as named tables of runs.
# An entry is a name (the report's row), its method and the overrides that make it; a
# table is a suite in some simulators with, per entry, how many training seeds it gets
# (0, 1, 2, ...: each one trains anew and is evaluated on the same starts, run seed 0).
entries:
  reference: {method: reference}
  expert: {method: expert}  # the scripted expert: what the privileged script reaches
  vitar: {method: vitar}
  act: {method: act}
  act_tactile: {method: act, overrides: [method.tactile=true]}
  tactile_vla: {method: tactile_vla}
  ppo_option: {method: ppo_option}
  sac_residual: {method: sac_residual}
  # ablations of ViTaR (the paper's Table 3 families)
  vitar_no_scene: {method: vitar, overrides: [method.use_scene=false]}
  vitar_no_m: {method: vitar, overrides: [method.use_m=false]}

tables:
  univtac_pybullet:
    suite: univtac
    sims: [pybullet]
    seeds: {reference: 1, vitar: 3, act: 3, act_tactile: 3, ppo_option: 3, tactile_vla: 1,
            sac_residual: 1}
  physical_pybullet:
    suite: physical
    sims: [pybullet]
    seeds: {reference: 1, vitar: 3, act_tactile: 3, act: 1, tactile_vla: 1, ppo_option: 1,
            sac_residual: 1}
  univtac_others:
    suite: univtac
    sims: [maniskill, robosuite]
    seeds: {reference: 1, vitar: 1, act: 1, act_tactile: 1, tactile_vla: 1, ppo_option: 1,
            sac_residual: 1}
  ablations_pybullet:
    suite: univtac
    sims: [pybullet]
    seeds: {reference: 1, vitar: 1, vitar_no_scene: 1, vitar_no_m: 1}
