"""Stopping a service on SIGINT/SIGTERM without taking any lock in a signal handler.

A Python signal handler runs in the main thread between two bytecodes, wherever that thread
is, including inside a ``threading`` primitive. A handler that calls ``Event.set`` while the
main thread is inside the same Event's ``wait`` (or inside an earlier handler's ``set``: two
signals in a row, e.g. Ctrl-C then the emulator's SIGTERM to its plant) waits for a lock its
own thread holds, for good. That is how a plant came to ignore SIGTERM and keep its port
(issue 12).

So the handler installed here only notes the signal number. The C-level handler also writes
it to a pipe (``signal.set_wakeup_fd``), and a watcher thread reading that pipe calls the
stop callbacks: from there, a lock the main thread holds is just waited for until it is
released.

    stops = StopSignals().install()   # main thread, before anything slow
    ...
    stops.add(service.stop)           # called on the first signal (at once if one came)
    service.run()
"""

from __future__ import annotations

import atexit
import logging
import os
import select
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable
from typing import NoReturn

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
SERVICE_EXIT_AFTER_S = 5.0
"""The services' last resort (``exit_after_s``): a clean stop takes well under a second
(issue 12 asks for 2 s), so a shutdown still running after 5 s is stuck."""
_log = logging.getLogger("hfa_bus.stopping")


def die_with_parent() -> None:
    """In a child, before exec (``preexec_fn``): SIGTERM when the parent dies, even by
    SIGKILL (Linux PR_SET_PDEATHSIG). Without it a killed emulator left its plant running
    (seen once). Elsewhere than Linux: nothing."""
    import ctypes

    try:
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # 1 = PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


class StopSignals:
    """SIGINT/SIGTERM become calls of the registered stop callbacks, on a watcher thread.

    Parameters
    ----------
    signals
        The signals that mean "stop" (default SIGINT and SIGTERM).
    exit_after_s
        Last resort: if the process is still running this long after the first stop
        signal, it says so on stderr and exits at once with status 1 (``os._exit``, no
        cleanup), so a stuck shutdown cannot keep its ports. None: never.
    prog
        Name in that message.
    """

    def __init__(self, signals: Iterable[int] = STOP_SIGNALS, *,
                 exit_after_s: float | None = None, prog: str = "") -> None:
        self.signals = tuple(int(s) for s in signals)
        self.exit_after_s = exit_after_s
        self.prog = prog or os.path.basename(sys.argv[0] or "python")
        self.received: int | None = None
        """The number of the first stop signal, or None."""
        self._callbacks: list[Callable[[], object]] = []
        self._lock = threading.Lock()  # between add() and the watcher; never in the handler
        self._fired = False
        self._previous: dict[int, object] = {}
        self._previous_fd: int | None = None
        self._r = self._w = -1
        self._watcher: threading.Thread | None = None

    @property
    def requested(self) -> bool:
        """True once a stop signal has arrived."""
        return self.received is not None

    def install(self) -> StopSignals:
        """Install the handlers and start the watcher (main thread only); returns self."""
        if threading.current_thread() is not threading.main_thread():
            raise RuntimeError("StopSignals.install() must be called from the main thread")
        if self._watcher is not None:
            raise RuntimeError("StopSignals already installed")
        self._r, self._w = os.pipe()
        os.set_blocking(self._w, False)  # set_wakeup_fd needs it; a full pipe loses nothing
        self._watcher = threading.Thread(target=self._watch, name="stop-signals", daemon=True)
        self._watcher.start()
        self._previous_fd = signal.set_wakeup_fd(self._w, warn_on_full_buffer=False)
        for s in self.signals:
            self._previous[s] = signal.signal(s, self._note)
        atexit.register(self._ignore_at_exit)
        return self

    def add(self, callback: Callable[[], object]) -> None:
        """Call ``callback()`` on the first stop signal (now, on this thread, if one came)."""
        with self._lock:
            if not self._fired:
                self._callbacks.append(callback)
                return
        self._call(callback)

    def uninstall(self) -> None:
        """Put the previous handlers back and end the watcher (main thread only)."""
        if self._watcher is None:
            return
        atexit.unregister(self._ignore_at_exit)
        for s, handler in self._previous.items():
            signal.signal(s, handler)
        signal.set_wakeup_fd(-1 if self._previous_fd is None else self._previous_fd)
        os.close(self._w)  # the watcher reads end-of-file and returns
        self._watcher.join(2.0)
        os.close(self._r)
        self._watcher = None

    def _ignore_at_exit(self) -> None:
        # The interpreter puts the default handlers back while it finalizes, so a second
        # Ctrl-C or SIGTERM arriving then killed a process that had already cleaned up
        # (status -2/-15 instead of its own). It is exiting: ignore them (Python leaves an
        # ignored signal alone). A stuck exit still has exit_after_s, and SIGKILL.
        if self._watcher is not None:
            for s in self.signals:
                signal.signal(s, signal.SIG_IGN)

    # -- the handler: main thread, any moment --------------------------------------------
    def _note(self, signum: int, _frame) -> None:
        # Only an attribute store: no lock, no I/O, nothing that can wait on the main
        # thread itself. The watcher does the rest.
        if self.received is None:
            self.received = signum

    # -- the watcher thread --------------------------------------------------------------
    def _watch(self) -> None:
        give_up_at = None
        while True:
            timeout = None if give_up_at is None else max(0.0, give_up_at - time.monotonic())
            try:
                ready, _, _ = select.select([self._r], [], [], timeout)
                data = os.read(self._r, 512) if ready else None
            except OSError:
                return
            if data == b"":
                return  # uninstalled
            if data is None:  # the stop has taken longer than exit_after_s
                self._exit_now()
                return
            signum = next((b for b in data if b in self.signals), None)
            if signum is not None and self._fire(signum) and self.exit_after_s is not None:
                give_up_at = time.monotonic() + self.exit_after_s

    def _fire(self, signum: int) -> bool:
        with self._lock:
            if self._fired:
                return False
            self._fired = True
            callbacks, self._callbacks = self._callbacks, []
        if self.received is None:
            self.received = signum
        for cb in callbacks:
            self._call(cb)
        return True

    @staticmethod
    def _call(callback: Callable[[], object]) -> None:
        try:
            callback()
        except Exception:  # one failing callback must not keep the others from stopping
            _log.exception("stop callback %r failed", callback)

    def _exit_now(self) -> None:
        name = signal.Signals(self.received).name if self.received else "the stop signal"
        msg = (f"{self.prog}: still stopping {self.exit_after_s:g} s after {name}: "
               f"exiting without cleanup\n")
        try:
            os.write(2, msg.encode())
        finally:
            os._exit(1)


def exit_process(code: int | None) -> NoReturn:
    """End a service process once it has cleaned up: run the ``atexit`` functions, flush
    stdout and stderr, and leave with ``os._exit(code)``, skipping Python's module teardown.

    Tearing every module down (numba, llvmlite, numpy, zenoh) took 0.15-0.4 s of a plant
    stop that is otherwise 20 ms on an idle machine, and over a second on this loaded
    2-core one (issue 12 asks for 2 s). By then the service has closed its bus and files;
    non-daemon threads (an unfinished learning solve) are not waited for.
    """
    try:
        atexit._run_exitfuncs()  # logging.shutdown, StopSignals, anything registered
    finally:
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError):  # closed, or a reader that went away
                pass
        os._exit(int(code or 0))
