"""The `harness` command as the tests run it: in this process by default, as a subprocess
where the process itself is under test.

A `python -m harness` subprocess pays ~5-9 s of imports (MLflow and its SQLAlchemy store)
before it does anything; the CLI tests made ~50 such calls, a third of `make test`. In this
process those imports are paid once per test worker. The call still sees what a user's
shell gives it: its own working directory, environment (without the caller's
MLFLOW_TRACKING_URI), stdin, stdout and stderr, and an exit status, SystemExit and uncaught
errors included. The environment, cwd and stdin are put back afterwards; what a command sets
process-wide beyond them (the trainers' torch deterministic mode and thread count) stays.

`isolated=True` runs a real subprocess: for what only a process shows (the entry point
itself, output the engines print below Python, a run that must not share this process's
Ray). An in-process call past its `timeout` dumps every thread's traceback and ends the
test worker (faulthandler), so a hang fails its test instead of stalling the suite.
"""

from __future__ import annotations

import faulthandler
import io
import os
import subprocess
import sys
import traceback
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path


def harness(*args: str, cwd: Path, env_extra: dict | None = None, timeout: float = 300,
            input_text: str | None = None, isolated: bool = False
            ) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "MLFLOW_TRACKING_URI"}
    env.update(env_extra or {})
    if isolated:
        return subprocess.run([sys.executable, "-m", "harness", *args], cwd=cwd, env=env,
                              capture_output=True, text=True, timeout=timeout,
                              input=input_text if input_text is not None else "")
    return _in_process(list(args), Path(cwd), env, input_text or "", timeout)


def _in_process(args: list[str], cwd: Path, env: dict[str, str], input_text: str,
                timeout: float) -> subprocess.CompletedProcess:
    from harness.cli import main

    saved_env, saved_cwd, saved_stdin = dict(os.environ), os.getcwd(), sys.stdin
    out, err = io.StringIO(), io.StringIO()
    os.environ.clear()
    os.environ.update(env)
    os.chdir(cwd)
    sys.stdin = io.StringIO(input_text)
    faulthandler.dump_traceback_later(timeout, exit=True)
    try:
        with redirect_stdout(out), redirect_stderr(err):
            try:
                code = main(args)
            except SystemExit as exc:  # what `sys.exit(main())` would have made of it
                code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
                if exc.code is not None and not isinstance(exc.code, int):
                    print(exc.code, file=sys.stderr)
            except Exception:  # an uncaught error: Python's exit status and traceback
                traceback.print_exc()
                code = 1
    finally:
        faulthandler.cancel_dump_traceback_later()
        sys.stdin = saved_stdin
        os.chdir(saved_cwd)
        os.environ.clear()
        os.environ.update(saved_env)
    return subprocess.CompletedProcess(["harness", *args], code, out.getvalue(), err.getvalue())
