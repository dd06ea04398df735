"""The runtime: running episodes and jobs, wherever and however many.

`rollout` runs one episode (base chunk -> method -> clip -> execute -> judge); `bases` are
the frozen base policies it is given; `method` is the API every method implements;
`branches` the restored-state branching that methods learn from; `jobs` the work a worker
runs; `worker` and `executors` where (in-process, local processes); `journal` makes results
durable; `tracking` is the one place that talks to MLflow; `protocol` fixes seeds and suites.
"""
