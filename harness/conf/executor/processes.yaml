# Local worker processes; null workers = one per core.
name: processes
workers: null
retries: 0          # a lost episode (worker died, timed out) runs again this often
job_timeout_s: null # wall-clock limit per episode or job, seconds (processes only)
