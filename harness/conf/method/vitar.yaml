# ViTaR (methods/vitar/): every ablation of the paper is a value here, e.g.
#   harness run method=vitar method.use_z=false variant=wo_tac
# Defaults are the paper's (Supplementary, "Reported Training and Inference Settings").
name: vitar
residual_fraction: 0.25   # residual size per step, fraction of the per-action safety bound
option_set: structured    # structured | random (the matched random 7D control)
use_m: true               # false: "w/o State" (m_i dropped from x_i)
use_z: true               # false: "w/o Tac" (z_i dropped from the scale model)
fixed_scale: null         # a constant gain in [0, 1]: "Fixed Scale"
egm_loss: restore         # raw_score | pair_rank | gap | restore (full EGM)
ram: full                 # egm_greedy | outcome_only | effect_only | unweighted | two_stage | full
restoration: downweight   # strict_pass | downweight | none | relaxed
training_episodes: 20     # reference rollouts on training seeds that fix the dictionary
branches:
  groups: 20              # decision groups per task (paper: 20)
  held_out_groups: 10     # extra groups for the offline diagnostics only
  residuals_per_group: 4  # 5 branches per group: base + 4 residuals
  intervention_chunks: 1
  continuation_chunks: 30
  max_chunks: 70
  restore_tolerance: 1.0e-4
  relaxed_restore_tolerance: 1.0e-2
score:                    # q = w . phi, used only within a group
  success: 1.0
  progress: 0.5
  unsafe: -0.5
  retention: 0.2
  restoration: 0.1
  delta: 0.05
  kappa_failed_restore: 0.25
train:
  width: 128
  lr: 1.0e-3
  weight_decay: 1.0e-4
  batch_size: 128
  epochs: 120
  seed: 0
  lambda_adapt: 1.0
  lambda_alpha: 1.0
  rho: 0.5
  tau_a: 0.15
  tau_g: 0.2
  c_alpha: 0.5
  residual_mass: 0.05
