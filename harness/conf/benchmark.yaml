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
  # over a frozen learned base: table univtac_pybullet's ACT (training seed 0)
  act_alone: {method: reference, overrides: [base=policy,
                                             base.model=univtac_pybullet__pybullet__act__t0]}
  vitar_over_act: {method: vitar, overrides: [base=policy,
                                              base.model=univtac_pybullet__pybullet__act__t0]}
  ppo_over_act: {method: ppo_option, overrides: [base=policy,
                                                 base.model=univtac_pybullet__pybullet__act__t0]}

tables:
  univtac_pybullet:
    suite: univtac
    sims: [pybullet]
    publish: docs/results/univtac_pybullet.md
    seeds: {reference: 1, vitar: 3, act: 3, act_tactile: 3, ppo_option: 3, tactile_vla: 1,
            sac_residual: 1}
  physical_pybullet:
    suite: physical
    sims: [pybullet]
    publish: docs/results/physical_pybullet.md
    seeds: {reference: 1, vitar: 3, act_tactile: 3, act: 1, tactile_vla: 1, ppo_option: 1,
            sac_residual: 1}
  univtac_others:
    suite: univtac
    sims: [maniskill, robosuite]
    publish: docs/results/univtac_maniskill_robosuite.md
    seeds: {reference: 1, vitar: 1, act: 1, act_tactile: 1, tactile_vla: 1, ppo_option: 1,
            sac_residual: 1}
  over_act_pybullet:  # after univtac_pybullet (its ACT is the base)
    suite: univtac
    sims: [pybullet]
    focus: vitar_over_act
    publish: docs/results/over_act_pybullet.md
    seeds: {act_alone: 1, vitar_over_act: 1, ppo_over_act: 1}

# The other pages of docs/results/, each made by the command that measures it, at the
# benchmark's commit, once its tables (`after`) have finished: `harness benchmark
# pages=[all]` (or pages=[speed,...]). {output_dir} is the benchmark's; a command starting
# with harness or python runs in this interpreter, pinned like the runs.
pages:
  speed: {command: [python, -m, benchmarks.speed, --publish, docs/results/speed.md]}
  parity:
    command: [harness, parity, "output_dir={output_dir}/parity", publish=docs/results/parity.md]
  parity_evaluation:
    command: [harness, parity, cohort=evaluation, "output_dir={output_dir}/parity",
              publish=docs/results/parity_evaluation.md]
  tactile:
    command: [harness, tactile, "output_dir={output_dir}/tactile",
              publish=docs/results/tactile.md]
  ablations:
    command: [harness, ablations, progress_bar=false, "output_dir={output_dir}/ablations",
              publish=docs/results/ablations.md]
  stability_univtac:
    after: [univtac_pybullet]
    command: [harness, stability, run=univtac_pybullet__pybullet__vitar__t0,
              "output_dir={output_dir}", groups=35, publish=docs/results/stability_univtac.md]
  stability_physical:
    after: [physical_pybullet]
    command: [harness, stability, run=physical_pybullet__pybullet__vitar__t0,
              "output_dir={output_dir}", groups=16, publish=docs/results/stability_physical.md]
  multiscale:
    after: [ablations]
    command: [harness, multiscale, "run=latest:variant=full", "no_tactile_run=latest:variant=wo_tac",
              "output_dir={output_dir}/ablations", states=35, publish=docs/results/multiscale.md]
  trials:
    command: [harness, trials, "methods=[reference,vitar]", "output_dir={output_dir}/trials",
              publish=docs/results/trials.md]
  # the imitation baselines' learning curves on held-out training seeds: what set `steps`.
  # The 3000-step point is the univtac table's own training seed 0 (its models, not a
  # second training of the same ones): the curve describes the models in the table.
  learning_curve_act:
    after: [univtac_pybullet]
    command: [python, -m, benchmarks.learning, --curve, "500", "1000", "3000", --methods, act,
              --tasks, lift_bottle, pull_out_key, lift_can, put_bottle, insert_HDMI,
              insert_tube, grasp_classify, --episodes, "40", --cache, "{output_dir}/curve",
              --trained, "act:3000={output_dir}/univtac_pybullet__pybullet__act__t0/train",
              --publish, docs/results/learning_curve_act.md]
  learning_curve_act_tactile:
    after: [univtac_pybullet]
    command: [python, -m, benchmarks.learning, --curve, "500", "1000", "3000", --methods, act,
              --settings, tactile=true, --tasks, lift_bottle, pull_out_key, lift_can,
              put_bottle, insert_HDMI, insert_tube, grasp_classify, --episodes, "40",
              --cache, "{output_dir}/curve", --trained,
              "act:3000={output_dir}/univtac_pybullet__pybullet__act_tactile__t0/train",
              --publish, docs/results/learning_curve_act_tactile.md]
  learning_curve_tactile_vla:
    after: [univtac_pybullet]
    command: [python, -m, benchmarks.learning, --curve, "500", "1000", "3000", --methods,
              tactile_vla, --tasks, lift_bottle, pull_out_key, lift_can, put_bottle,
              insert_HDMI, insert_tube, grasp_classify, --episodes, "40", --cache,
              "{output_dir}/curve", --trained,
              "tactile_vla:3000={output_dir}/univtac_pybullet__pybullet__tactile_vla__t0/train",
              --publish, docs/results/learning_curve_tactile_vla.md]
  rl_learning:
    command: [python, -m, benchmarks.rl_learning, --tasks, lift_can, lift_bottle, --episodes,
              "100", --json, "{output_dir}/rl_learning.json", --publish,
              docs/results/rl_learning.md]
  report:
    after: [univtac_pybullet, physical_pybullet, ablations]
    command: [harness, report, "stores=[{output_dir},{output_dir}/ablations]",
              output=docs/results/report]
