"""Base servers for the tests of the bases that talk to one (base=remote, base=openpi):
`harness serve-base` in a subprocess of this checkout's code, or the HTTP app in a thread
of this process (`Served`)."""

from __future__ import annotations

import asyncio
import http.client
import json
import os
import re
import select
import subprocess
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from harness.bases.remote.server import make_app

ROOT = Path(__file__).resolve().parent.parent
SERVING = re.compile(r"serving base \w+ on ((?:http|ws)://127\.0\.0\.1:\d+)")


@contextmanager
def served_base(log_dir: Path, *settings: str) -> Iterator[str]:
    """`harness serve-base port=0 SETTINGS...` until the block ends; yields the URL its
    first line names (stderr in log_dir, quoted when it does not start)."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])]))
    log_path = log_dir / "stderr.log"
    with open(log_path, "w") as log:
        proc = subprocess.Popen([sys.executable, "-m", "harness", "serve-base", "port=0",
                                 *settings], cwd=ROOT, env=env, stdout=subprocess.PIPE,
                                stderr=log, text=True)
        try:
            ready, _, _ = select.select([proc.stdout], [], [], 60)
            line = proc.stdout.readline() if ready else ""
            match = SERVING.search(line)
            assert match, (f"the server did not start: {line!r}, exit code {proc.poll()}, "
                           f"stderr: {log_path.read_text()[-2000:]}")
            yield match.group(1)
        finally:
            proc.terminate()
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


class Served:
    """An app on a free loopback port, in a thread of this process."""

    def __init__(self, service, request_timeout_s: float = 30.0) -> None:
        from aiohttp import web

        self.ready = threading.Event()

        async def main() -> None:
            self.runner = web.AppRunner(make_app(service, request_timeout_s), access_log=None)
            await self.runner.setup()
            site = web.TCPSite(self.runner, "127.0.0.1", 0)
            await site.start()
            self.port = self.runner.addresses[0][1]
            self.stop = asyncio.Event()
            self.ready.set()
            await self.stop.wait()
            await self.runner.cleanup()

        def run() -> None:
            self.loop = asyncio.new_event_loop()
            try:
                self.loop.run_until_complete(main())
            finally:
                self.loop.close()  # else its ResourceWarning lands in a later test

        self.thread = threading.Thread(target=run, daemon=True)
        self.thread.start()
        assert self.ready.wait(10)

    def request(self, method: str, path: str, body: bytes | None = None,
                headers: dict | None = None) -> tuple[int, dict | None]:
        conn = http.client.HTTPConnection("127.0.0.1", self.port, timeout=20)
        try:
            conn.request(method, path, body=body, headers=headers or {})
            resp = conn.getresponse()
            data = resp.read()
        finally:
            conn.close()
        try:
            return resp.status, json.loads(data)
        except ValueError:
            return resp.status, None

    def post(self, path: str, payload) -> tuple[int, dict | None]:
        return self.request("POST", path, json.dumps(payload).encode(),
                            {"Content-Type": "application/json"})

    def close(self) -> None:
        self.loop.call_soon_threadsafe(self.stop.set)
        self.thread.join(10)
