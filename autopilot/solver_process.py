"""The learning solves and the episode persistence in a process of their own.

Why: the control path (a Sensors sample in, an ActuatorCommand out) runs in Python, and a
thread doing other Python work holds the same interpreter lock. Measured in ``make run``
(issue 12): 5839 commands over two learning runs with a worst gap of 149 ms and two plant
watchdog trips right after a solve ("refined gain applied"); the episode record alone is
hundreds of thousands of floats turned into JSON. A worker process has its own interpreter
lock, so nothing it does can delay a control step; the parent only pickles the job (a few
MB of arrays: a memory copy) and unpickles the result.

:class:`SolverProcess` is a small RPC: ``submit(kind, *args)`` returns a
``concurrent.futures.Future``; one reader thread in the parent waits on the pipe (blocking
in the OS, the interpreter lock released) and completes the futures. If the worker dies,
pending futures fail with a reason and the next ``submit`` starts a new worker; the
caller's own fallback decides what then (the service rejects that run and keeps the gain).

The worker is a plain child (``python -m autopilot.solver_process FD STATE_DIR``, one
socket pair for both directions), not a ``multiprocessing`` process: the spawn context
also leaves a resource-tracker process behind the service, which outlived it after a
clean stop (the 200-round stop test saw it). The worker dies with its parent (Linux
parent-death signal), ignores SIGINT (Ctrl-C reaches the whole process group; the parent
decides when it ends) and ends on EOF.
"""

from __future__ import annotations

import logging
import os
import queue
import signal
import socket
import subprocess
import sys
import threading
from concurrent.futures import Future
from multiprocessing.connection import Connection
from pathlib import Path

from hfa_bus.stopping import die_with_parent

log = logging.getLogger("autopilot.solver_process")


def _worker(conn, state_dir: str) -> None:
    """The worker's loop: ``(job_id, kind, args)`` in, ``(job_id, ok, value)`` out."""
    from autopilot.records import jsonable
    from autopilot.state_store import StateStore

    store = StateStore(state_dir)
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            return
        if msg is None:
            return
        job_id, kind, args = msg
        try:
            if kind == "solve":  # a methods.SolveJob: the method's solve, named by reference
                (job,) = args
                value = job.timed()
            elif kind == "save":
                name, record = args
                store.save(name, jsonable(record))
                value = None
            elif kind == "ping":
                value = os.getpid()
            else:
                raise ValueError(f"unknown job {kind!r}")
            conn.send((job_id, True, value))
        except Exception as exc:  # the worker reports, the parent decides
            try:
                conn.send((job_id, False, f"{type(exc).__name__}: {exc}"))
            except (OSError, ValueError):
                return


class SolverProcess:
    """One worker process for solves and saves (started lazily, restarted if it died)."""

    def __init__(self, state_dir: str | Path) -> None:
        self.state_dir = str(state_dir)
        self._lock = threading.Lock()
        self._proc = None
        self._conn = None
        self._reader: threading.Thread | None = None
        self._pending: dict[int, Future] = {}
        self._next = 0
        self._closed = False
        self.restarts = 0
        self._outbox: queue.SimpleQueue = queue.SimpleQueue()
        """Jobs to send: a sender thread writes them, so that ``submit`` never waits for
        the pipe (a few MB of data while the worker is busy)."""
        self._sender = threading.Thread(target=self._send_loop, name="irl-solver-sender",
                                        daemon=True)
        self._sender.start()

    @property
    def pid(self) -> int | None:
        return self._proc.pid if self._proc is not None else None

    def start(self) -> None:
        with self._lock:
            self._ensure()

    def _ensure(self) -> None:
        if self._closed:
            raise RuntimeError("solver process closed")
        if self._proc is not None and self._proc.poll() is None:
            return
        if self._proc is not None:
            self.restarts += 1
            log.warning("solver process %s ended (exit %s): starting a new one",
                        self._proc.pid, self._proc.returncode)
        ours, theirs = socket.socketpair()
        try:
            # A fresh interpreter (no fork of a process with zenoh threads); BLAS on one
            # thread so that a solve leaves the other core to the control path.
            proc = subprocess.Popen(
                [sys.executable, "-m", "autopilot.solver_process", str(theirs.fileno()),
                 self.state_dir], pass_fds=(theirs.fileno(),), stdin=subprocess.DEVNULL,
                env=dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1"),
                preexec_fn=die_with_parent)
        finally:
            theirs.close()
        parent = Connection(ours.detach())
        self._proc, self._conn = proc, parent
        self._reader = threading.Thread(target=self._read, args=(parent, proc),
                                        name="irl-solver-reader", daemon=True)
        self._reader.start()

    def submit(self, kind: str, *args) -> Future:
        """Queue a job (``solve`` or ``save``); returns at once."""
        fut: Future = Future()
        with self._lock:
            if self._closed:
                fut.set_exception(RuntimeError("solver process closed"))
                return fut
            job_id = self._next
            self._next += 1
            self._pending[job_id] = fut
        self._outbox.put((job_id, kind, args))
        return fut

    def _send_loop(self) -> None:
        while True:
            item = self._outbox.get()
            if item is None:
                return
            job_id = item[0]
            try:
                with self._lock:
                    self._ensure()
                    conn = self._conn
                conn.send(item)
            except Exception as exc:
                with self._lock:
                    fut = self._pending.pop(job_id, None)
                if fut is not None and not fut.done():
                    fut.set_exception(RuntimeError(f"solver process unavailable: {exc}"))

    def _read(self, conn, proc) -> None:
        while True:
            try:
                job_id, ok, value = conn.recv()
            except (EOFError, OSError):
                break
            with self._lock:
                fut = self._pending.pop(job_id, None)
            if fut is None:
                continue
            if ok:
                fut.set_result(value)
            else:
                fut.set_exception(RuntimeError(value))
        with self._lock:  # the worker is gone: fail what it had
            if self._proc is proc:
                failed, self._pending = self._pending, {}
            else:
                failed = {}
        for fut in failed.values():
            fut.set_exception(RuntimeError("solver process ended"))

    def close(self, timeout_s: float = 2.0) -> None:
        self._outbox.put(None)
        with self._lock:
            self._closed = True
            proc, conn = self._proc, self._conn
        if proc is None:
            return
        try:
            conn.send(None)
        except (OSError, ValueError):
            pass
        try:
            proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout_s)
        try:
            conn.close()
        except OSError:
            pass


def main(argv: list[str]) -> int:
    """The worker process: ``FD STATE_DIR``."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    fd, state_dir = int(argv[0]), argv[1]
    _worker(Connection(fd), state_dir)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
