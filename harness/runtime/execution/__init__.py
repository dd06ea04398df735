"""Where jobs run: the job types (`jobs`), what a worker holds (`worker`), the executors
(`executors`: serial, local processes, Ray actors in `ray_pool`) and the scheduler they
share, which loses one job, never the run (`pool`)."""
