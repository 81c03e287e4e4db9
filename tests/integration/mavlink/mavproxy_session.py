"""Run MAVProxy non-interactively: commands written to its stdin on a schedule, output kept."""

from __future__ import annotations

import os
import subprocess
import tempfile
import threading
import time

from .conftest import MAVPROXY


class MavproxySession:
    """``mavproxy.py --master URL`` with scripted stdin; read ``output`` (bounded in time)."""

    def __init__(self, master: str, logdir: str):
        self.logdir = logdir
        self._lines: list[str] = []
        self._lock = threading.Lock()
        env = dict(os.environ, PYTHONUNBUFFERED="1", HOME=logdir)
        self.proc = subprocess.Popen(
            [str(MAVPROXY), f"--master={master}", "--source-system=250",
             f"--logfile={os.path.join(logdir, 'mavproxy.tlog')}", f"--state-basedir={logdir}"],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
            cwd=logdir, env=env)
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            with self._lock:
                self._lines.append((time.monotonic(), line.rstrip("\n")))

    def send(self, command: str) -> None:
        self.proc.stdin.write(command + "\n")
        self.proc.stdin.flush()

    def lines(self) -> list[tuple[float, str]]:
        with self._lock:
            return list(self._lines)

    def wait_for(self, text: str, timeout_s: float) -> float | None:
        """Monotonic time of the first line containing ``text``, or None after the timeout."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for t, line in self.lines():
                if text in line:
                    return t
            time.sleep(0.05)
        return None

    def output(self) -> str:
        return "\n".join(line for _, line in self.lines())

    def close(self) -> None:
        try:
            self.send("exit")
        except (BrokenPipeError, OSError):
            pass
        try:
            self.proc.wait(5)
        except subprocess.TimeoutExpired:
            self.proc.terminate()
            try:
                self.proc.wait(5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)


def new_logdir() -> str:
    return tempfile.mkdtemp(prefix="mavproxy-")
