# Ray actors: a local Ray started by the harness (127.0.0.1, usage stats off), or an
# existing cluster. Needs the extra: pip install -e '.[ray]'.
name: ray
workers: null        # actors; null = one per core here, or per CPU of the cluster at `address`
address: null        # null: a local Ray; or head:6379, ray://head:10001, auto
retries: 0           # a lost episode (worker died, timed out) runs again this often
job_timeout_s: null  # wall-clock limit per episode or job, seconds
