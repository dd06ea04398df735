# Root config of `harness run`. Every key can be overridden on the command line:
#   harness run suite=univtac method=vitar sim=pybullet protocol=smoke episodes=5
# Groups: suite, sim, method and base are built from what is registered (their defaults
# live in each one's settings dataclass: `harness config method=vitar` prints them);
# realism, protocol and executor are the YAML files beside this one.
defaults:
  - realism: nominal   # the ideal robot; a suite may choose its own (physical -> physical)
  - suite: univtac
  - sim: pybullet
  - method: reference
  - base: scripted     # the frozen base every method adapts (the paper's frozen VLA)
  - protocol: full
  - executor: processes
  - _self_

tasks: null         # null: the suite's tasks; or a subset, e.g. tasks=[lift_can]
episodes: null      # null: the protocol's count per task
seed: 0             # run seed: the evaluation cohort (and the training seed, by default)
train_seed: null    # null: the run seed; else the seed a method trains under, same starts
variant: default    # ablation / configuration label, logged as the `variant` tag
output_dir: runs    # journals, summaries and (by default) the SQLite MLflow store
run_name: null      # null: {suite}__{method}__{variant}__{sim}__{seed}__{time}
resume: null        # a run name or folder under output_dir to continue
shard: null         # i/n: only every n-th episode of the run, from the i-th (harness merge)
progress_bar: true
portable: "off"     # pin numpy/torch/BLAS/numba kernels to x86-64-v3 or x86-64-v2 (numerics.py)
benchmark: null     # the `harness benchmark` id this run belongs to (its MLflow tag)
publish: null       # a Markdown file to write the run's tables to, stamped (docs/results/...)
videos: 2           # per task, MP4s of the first N successes and N failures (0: none)

rollout:
  chunk_size: 8       # H: steps in a base chunk
  open_loop_steps: 1  # steps executed per decision; the paper's num_open_loop_steps

tracking:
  uri: null           # null: $MLFLOW_TRACKING_URI, else sqlite:///<output_dir>/mlflow.db
