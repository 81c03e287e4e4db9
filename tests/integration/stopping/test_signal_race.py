"""Issue 12, item 2: a signal never hangs a service, even one landing while the main thread
holds a lock (the plant hung for good in ``Event.set`` called from its SIGTERM handler).

Each entry point runs under ``signal_storm``: once up, every condition its main thread
enters gets a signal delivered with the lock held, and signals keep coming every
millisecond. A handler that takes a ``threading`` lock deadlocks there every time; the
process must instead exit cleanly (its normal status and last words) within the 2 s budget
of issue 12 (plus the storm's own overhead, bounded here at 3 s).
"""

from __future__ import annotations

import subprocess
import sys
import time

import pytest

from hfa_harness.system import REPO

from .entry_points import entry_point, write_replay_recording

pytestmark = [pytest.mark.integration, pytest.mark.timeout(120)]
STOP_BUDGET_S = 3.0
DEADLINE_S = 8.0  # the storm dumps every stack and exits 1 after this


def _read_until(proc: subprocess.Popen, needle: str, timeout_s: float) -> tuple[bool, str]:
    """Read stderr until ``needle`` (True) or end of output / timeout (False)."""
    import select

    seen = ""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        r, _, _ = select.select([proc.stderr], [], [], 0.2)
        if not r:
            continue
        line = proc.stderr.readline()
        if not line:
            return False, seen
        seen += line
        if needle in line:
            return True, seen
    return False, seen


@pytest.mark.parametrize("name", ["plant run", "autopilot run", "autopilot sitl", "router",
                                  "hil record", "hil replay", "hil device"])
def test_a_storm_of_signals_at_the_worst_moments_stops_the_entry_point_cleanly(tmp_path, name):
    recording = write_replay_recording(tmp_path / "replay.hfar", 120.0) \
        if name == "hil replay" else None
    ep = entry_point(name, tmp_path, recording)
    proc = subprocess.Popen(
        [sys.executable, "-m", "tests.integration.stopping.signal_storm", "--deadline",
         str(DEADLINE_S), *ep.argv[1:]], cwd=REPO, stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True)
    try:
        armed, head = _read_until(proc, "STORM ARMED", 60.0)
        assert armed, f"the storm never armed: rc={proc.poll()}\n{head[-3000:]}"
        t_armed = time.monotonic()
        try:
            out, rest = proc.communicate(timeout=DEADLINE_S + 5.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            out, rest = proc.communicate(timeout=10)
        took = time.monotonic() - t_armed
        err = head + rest
        print(f"{name}: exited {took:.2f} s after the storm began, rc={proc.returncode}; "
              f"{err.strip().splitlines()[-1]}")
        assert proc.returncode == ep.clean_rc and ep.done in out, \
            f"rc={proc.returncode} after {took:.1f} s:\n{out[-2000:]}\n{err[-6000:]}"
        assert took <= STOP_BUDGET_S, f"{took:.2f} s to stop:\n{err[-3000:]}"
        sent = int(err.split("STORM SENT ")[1].split()[0])
        assert sent >= 1
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)
