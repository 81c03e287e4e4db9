"""``hfa_bus.stopping.StopSignals``: the handler only notes the signal, the callbacks run on
the watcher thread, once; a stuck shutdown is cut short by ``exit_after_s``."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import threading
import time

import pytest

from hfa_bus.stopping import StopSignals
from hfa_harness.system import REPO

pytestmark = pytest.mark.integration


def _wait(predicate, timeout_s: float = 2.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.005)
    return predicate()


def test_callbacks_run_once_on_the_watcher_thread_and_the_old_handlers_come_back():
    before = signal.getsignal(signal.SIGTERM)
    calls: list[str] = []
    stops = StopSignals().install()
    try:
        stops.add(lambda: calls.append(threading.current_thread().name))
        stops.add(lambda: 1 / 0)  # a failing callback is logged, the others still run
        stops.add(lambda: calls.append("third"))
        assert not stops.requested
        os.kill(os.getpid(), signal.SIGTERM)
        os.kill(os.getpid(), signal.SIGINT)
        assert _wait(lambda: len(calls) == 2)
        time.sleep(0.05)
        assert calls == ["stop-signals", "third"]  # once, not per signal, not in the handler
        assert stops.received == signal.SIGTERM and stops.requested
        late: list[str] = []
        stops.add(lambda: late.append(threading.current_thread().name))  # after: at once
        assert late == [threading.current_thread().name]
    finally:
        stops.uninstall()
    assert signal.getsignal(signal.SIGTERM) is before
    assert signal.set_wakeup_fd(-1) == -1  # the wake-up fd was put back too


def test_install_outside_the_main_thread_is_refused():
    errors: list[Exception] = []

    def attempt() -> None:
        try:
            StopSignals().install()
        except RuntimeError as exc:
            errors.append(exc)

    t = threading.Thread(target=attempt)
    t.start()
    t.join(5)
    assert errors and "main thread" in str(errors[0])


def test_a_shutdown_stuck_past_exit_after_s_exits_with_a_message(tmp_path):
    script = textwrap.dedent("""
        import time
        from hfa_bus.stopping import StopSignals
        StopSignals(exit_after_s=0.3, prog="stuck").install()
        print("up", flush=True)
        for _ in range(600):  # ignores the stop: 60 s at most
            time.sleep(0.1)
    """)
    proc = subprocess.Popen([sys.executable, "-c", script], cwd=REPO, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "up"
        t0 = time.monotonic()
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=10)
        took = time.monotonic() - t0
        assert proc.returncode == 1
        assert "stuck: still stopping 0.3 s after SIGTERM: exiting without cleanup" in err
        assert 0.3 <= took < 1.5
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(5)


def test_a_signal_during_exit_does_not_kill_a_process_that_cleaned_up():
    # Python restores the default handlers while it finalizes; a late second signal then
    # killed an already stopped process (status -15). Stop signals are ignored at exit.
    script = textwrap.dedent("""
        import os, signal, sys
        from hfa_bus.stopping import StopSignals

        class LateSignal:  # deleted with the modules, after Python reset the handlers
            def __del__(self, kill=os.kill, pid=os.getpid(), sig=signal.SIGTERM):
                kill(pid, sig)

        late = LateSignal()
        if sys.argv[1] == "installed":
            StopSignals().install()
        print("bye", flush=True)
    """)
    runs = {mode: subprocess.run([sys.executable, "-c", script, mode], cwd=REPO,
                                 capture_output=True, text=True, timeout=30)
            for mode in ("plain", "installed")}
    assert runs["plain"].returncode == -signal.SIGTERM  # what the late signal does otherwise
    r = runs["installed"]
    assert r.returncode == 0 and r.stdout.strip() == "bye", (r.returncode, r.stderr)
