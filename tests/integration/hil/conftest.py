"""Bounded child processes for the HIL tests: stdout lines on a queue, stderr to a file.

(stderr goes to a file rather than an unread pipe, so a chatty child never blocks.)
Every child is killed by PID at the end of its test.
"""

from __future__ import annotations

import os
import queue
import subprocess
import sys
import threading

import pytest

from tests.integration.bus.conftest import REPO


class Child:
    def __init__(self, args: list[str], log_path) -> None:
        env = {k: v for k, v in os.environ.items() if not k.startswith("HFA_")}
        env.update(PYTHONPATH=str(REPO), PYTHONUNBUFFERED="1")
        self.log_path = log_path
        self._log = open(log_path, "w")  # noqa: SIM115 - closed in stop()
        self.proc = subprocess.Popen([sys.executable, *args], cwd=REPO, env=env,
                                     stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                     stderr=self._log, text=True)
        self.lines: queue.SimpleQueue[str] = queue.SimpleQueue()
        threading.Thread(target=self._pump, daemon=True).start()

    def _pump(self) -> None:
        for line in self.proc.stdout:  # type: ignore[union-attr]
            self.lines.put(line.rstrip("\n"))

    def wait_line(self, timeout_s: float) -> str:
        try:
            return self.lines.get(timeout=timeout_s)
        except queue.Empty:
            raise AssertionError(f"no output from {self.proc.args} in {timeout_s} s; "
                                 f"alive={self.proc.poll() is None}; log: {self.log()}") from None

    def log(self, tail: int = 3000) -> str:
        self._log.flush()
        return self.log_path.read_text()[-tail:]

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait(timeout=10)
        if self.proc.stdout:
            self.proc.stdout.close()
        self._log.close()


@pytest.fixture
def spawn(tmp_path):
    """spawn(args) -> Child (``python args...`` in the repository); killed at the end."""
    children: list[Child] = []

    def start(args: list[str]) -> Child:
        child = Child(args, tmp_path / f"child{len(children)}-{args[1]}.log")
        children.append(child)
        return child

    yield start
    for c in children:
        c.stop()
