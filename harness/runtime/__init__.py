"""The runtime: running episodes and jobs, wherever and however many, and keeping what they
give. Three rooms, each importing only the ones below it (`make lint` holds them to it):

- `records`   what a run keeps: the journal, MLflow (tracking, its outbox), progress lines,
              episode videos, the demonstrations dataset;
- `execution` where jobs run: the job types, the worker, the executors (serial, processes,
              Ray) and the scheduler they share;
- `episode`   one episode and what it is made of: the rollout, the method and base APIs,
              the simulator a run uses, perception, contact events, restored-state
              branches, the privileged expert, suites and seeds.
"""
