"""SIM_ETA_DEG: a ground station's write moves a simulated plant's trim; the plant's
reported trim is shown back.

Two threads write the parameter: the MAVLink server's (a ground station's PARAM_SET)
and the service loop's (the plant's ``PlantStatus.eta0_rad`` shown back). The binding
must tell its own writes from a ground station's, and must not overwrite a ground
station's value before the plant has answered it:

- its own writes are marked in thread-local state, so a ground station's write made
  meanwhile on the MAVLink thread is never taken for an echo of the mirror (it was, with
  one flag shared by both threads: a SIM_ETA_DEG write was lost now and then and the
  plant never moved);
- it writes the plant's trim when the plant's REPORT changes (a new status), when a
  request is refused, or when an accepted request has not been confirmed by the plant
  within ``CONFIRM_S`` (then it also says so), never merely because the parameter and
  the last report differ (that reverted a fresh write before the plant could answer);
- a write is pending from before its request is sent, so the plant's answer to an earlier
  move, shown meanwhile, cannot overwrite it;
- the mirror writes only over the value it knows the parameter holds (compare and set in
  the store), so a ground station's write that the store has taken and whose listener has
  not run yet is not overwritten either.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable

CONFIRM_S = 5.0
"""Wall time an accepted trim move may go unconfirmed by the plant's status."""

PARAM = "SIM_ETA_DEG"


class SimEtaBinding:
    """Binds ``SIM_ETA_DEG`` to the plant's trim (module docstring).

    ``request_move(eta_rad) -> Outcome`` asks the plant; ``plant_eta_rad()`` is the
    plant's last reported trim (None before any report); ``emit`` says what happened.
    ``on_param_change`` is the parameter store's listener; ``tick(now_s)`` runs once per
    loop iteration on the service thread.
    """

    def __init__(self, params, request_move: Callable[[float], object],
                 plant_eta_rad: Callable[[], float | None],
                 emit: Callable[[str], None] = lambda text: None) -> None:
        self._params = params
        self._request_move = request_move
        self._plant_eta_rad = plant_eta_rad
        self._emit = emit
        self._own = threading.local()
        self._lock = threading.Lock()
        self._shown_deg: float | None = None  # the plant report last written
        self._last_deg = float(params.get(PARAM))  # what the binding knows the store holds
        self._seen = 0  # ground-station writes seen by on_param_change
        self._pending: tuple[float, float | None] | None = None  # (deg, deadline)

    # -- a ground station's write (any thread) -------------------------------------------
    def on_param_change(self, name: str, value) -> None:
        if name != PARAM or getattr(self._own, "writing", False):
            return
        # Pending BEFORE the request: the plant's answer to an earlier move may be shown
        # by the service thread meanwhile, and must not overwrite this value (it did: the
        # parameter flipped back to the previous trim until the plant's answer came).
        mine = (round(float(value), 3), None)  # deadline set by the next tick
        with self._lock:
            before = self._last_deg
            self._pending = mine
            self._last_deg = float(value)
            self._seen += 1
        outcome = self._request_move(math.radians(float(value)))
        if not outcome.accepted:  # the service said why; show what the plant flies
            with self._lock:
                if self._pending is not mine:
                    return  # a newer write is pending: it speaks for the parameter now
                self._pending = None
            if not self._show():  # no report yet: what it said before
                self._write(before)

    # -- the plant's report (service thread) ---------------------------------------------
    def tick(self, now_s: float) -> None:
        reported = self._reported_deg()
        with self._lock:
            pending = self._pending
            if pending is not None and pending[1] is None:
                pending = self._pending = (pending[0], now_s + CONFIRM_S)
            confirmed = (pending is not None and reported is not None
                         and abs(reported - pending[0]) < 0.005)
            late = pending is not None and not confirmed and now_s >= pending[1]
            if confirmed or late:
                self._pending = None
        if late:
            self._emit(f"trim move to {pending[0]:g} deg not confirmed by the plant "
                       f"in {CONFIRM_S:g} s")
            self._show()
        elif reported is not None and reported != self._shown_deg:
            self._show()

    def _reported_deg(self) -> float | None:
        eta = self._plant_eta_rad()
        if eta is None or not math.isfinite(eta):
            return None
        return round(math.degrees(eta), 3)

    def _show(self) -> bool:
        """Write the plant's reported trim; False if there is no report, or a ground
        station's value waits for the plant's answer (or has just been stored)."""
        reported = self._reported_deg()
        if reported is None or not self._write(reported):
            return False
        self._shown_deg = reported
        return True

    def _write(self, value_deg: float) -> bool:
        """Write ``value_deg`` unless a ground station's write waits for the plant or has
        been stored and not yet seen by ``on_param_change``: the store compares and sets
        under its own lock (``set_internal_if``), since the store takes a write before it
        calls its listeners and a check made here beforehand would leave that window open
        (a report shown in it read back over the fresh write until the plant confirmed)."""
        d = self._params.definition(PARAM)
        value_deg = float(min(max(value_deg, d.minimum), d.maximum))
        with self._lock:
            if self._pending is not None:
                return False
            expected, seen = self._last_deg, self._seen
        self._own.writing = True
        try:
            ok = self._params.set_internal_if(PARAM, value_deg, expected).ok
        finally:
            self._own.writing = False
        if ok:
            with self._lock:
                if self._seen == seen:  # else a newer write's listener has spoken
                    self._last_deg = value_deg
        return ok
