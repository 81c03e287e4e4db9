"""Run ``python -m MODULE ARGS`` with SIGTERM/SIGINT delivered at the worst moments (issue 12).

    python -m tests.integration.stopping.signal_storm [--arm-after S] [--period S]
        [--max-signals N] [--deadline S] MODULE [ARGS...]

A Python signal handler runs in the main thread between two bytecodes, wherever that thread
is. A handler that takes a lock the main thread already holds (``Event.set`` while the loop is
inside ``Event.wait``, or while an earlier handler is inside ``Event.set``) blocks for good:
the hang of issue 12. Real signals hit that window rarely; this harness hits it every time:

- every ``threading.Condition`` the main thread enters (``Event.set``, ``Event.wait``, queues)
  gets a signal delivered once its lock is held: a helper thread sends the signal to itself
  (so only the C-level handler runs there) and confirms, and the Python handler then runs in
  the main thread at its next bytecode, lock held;
- meanwhile the helper sends one every ``--period`` seconds: signals at a high rate while
  the loop sleeps.

It arms ``--arm-after`` seconds after the entry point installed its SIGTERM handler (prints
``STORM ARMED`` on stderr), sends at most ``--max-signals`` in all and, if the process is
still alive ``--deadline`` seconds after arming, dumps every thread's stack (faulthandler)
and exits 1. At a normal exit it prints ``STORM SENT <n> HELD <m>`` (m of the n signals
were delivered with a condition's lock held by the main thread).
"""

from __future__ import annotations

import _thread
import argparse
import atexit
import faulthandler
import random
import runpy
import signal
import sys
import threading
import time

MAIN = _thread.get_ident()
_request = _thread.allocate_lock()  # released by the main thread: "send one now"
_request.acquire()
_sent_one = _thread.allocate_lock()  # released by the helper once it has sent it
_sent_one.acquire()
_state = {"armed": False, "sent": 0, "held": 0, "max": 0}


class StormCondition(threading.Condition):
    """``threading.Condition`` whose ``__enter__`` has a signal delivered, lock held."""

    def __enter__(self):
        entered = super().__enter__()
        if (_state["armed"] and _thread.get_ident() == MAIN
                and _state["sent"] < _state["max"]):
            _state["held"] += 1
            _request.release()
            _sent_one.acquire()  # the Python handler runs right after this call returns
        return entered


def _helper(arm_after_s: float, period_s: float, deadline_s: float, seed: int) -> None:
    rng = random.Random(seed)
    me = _thread.get_ident()
    installed_at = None
    while not _state["armed"]:
        handler = signal.getsignal(signal.SIGTERM)
        if callable(handler):
            installed_at = installed_at or time.monotonic()
            if time.monotonic() - installed_at >= arm_after_s:
                faulthandler.dump_traceback_later(deadline_s, exit=True)
                print("STORM ARMED", file=sys.stderr, flush=True)
                _state["armed"] = True
                break
        time.sleep(0.01)
    while True:
        requested = _request.acquire(timeout=period_s)
        if _state["sent"] < _state["max"]:
            _state["sent"] += 1
            # Thread-directed to this thread: the C handler runs here, the Python handler
            # in the main thread at its next bytecode.
            signal.pthread_kill(me, rng.choice((signal.SIGTERM, signal.SIGINT)))
        if requested:
            _sent_one.release()


def main() -> None:
    p = argparse.ArgumentParser(prog="signal_storm")
    p.add_argument("--arm-after", type=float, default=1.0)
    p.add_argument("--period", type=float, default=0.001)
    p.add_argument("--max-signals", type=int, default=500)
    p.add_argument("--deadline", type=float, default=8.0)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("module")
    p.add_argument("args", nargs=argparse.REMAINDER)
    args = p.parse_args()
    _state["max"] = args.max_signals
    # Before the entry point imports anything: every Event, Queue and Condition it makes
    # from now on is a StormCondition underneath.
    threading.Condition = StormCondition
    atexit.register(lambda: print(f"STORM SENT {_state['sent']} HELD {_state['held']}",
                                  file=sys.stderr, flush=True))
    threading.Thread(target=_helper, args=(args.arm_after, args.period, args.deadline,
                                           args.seed), daemon=True, name="storm").start()
    sys.argv = [args.module, *args.args]
    runpy.run_module(args.module, run_name="__main__", alter_sys=True)


if __name__ == "__main__":
    main()
