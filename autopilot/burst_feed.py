"""The plant's ``SensorBurst`` stream as the control step needs it: subscribed on demand, and
each step's burst matched to its ``Sensors``.

The plant publishes bursts only while somebody subscribes (half the per-step messages of an
idle vehicle, issue 13), so the feed holds the subscription only while the core wants bursts
(:meth:`BurstFeed.sync`) or a learning request has asked for them (:meth:`hold`). The plant
publishes a step's burst just before its ``Sensors``, but the two keys have their own
subscribers and the sensors can overtake it (measured: about a quarter of the steps in
lockstep), so :meth:`BurstFeed.for_step` waits briefly for it once bursts have been seen.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable

from autopilot.boundary import Burst, burst_from_view
from hfa_bus import Bus, DropCounter, SensorBurst

BURST_WAIT_S = 0.005
"""Longest wait for a step's ``SensorBurst`` after its ``Sensors`` (see ``for_step``)."""
BURST_START_WAIT_S = 0.2
"""Longest wait, on a learning request, for the first burst after subscribing to them."""


class BurstFeed:
    """One vehicle's burst subscription (``key``), wanted while ``wanted()`` says so."""

    def __init__(self, bus: Bus, key: str, wanted: Callable[[], bool],
                 clock: Callable[[], float]) -> None:
        self.bus, self.key, self.wanted, self.clock = bus, key, wanted, clock
        self.drops = DropCounter(key)
        self.missed = 0
        """Steps whose burst did not come within ``BURST_WAIT_S``."""
        self._cv = threading.Condition()
        self._latest = None
        self._seen = False
        self._sub = None
        self._lock = threading.Lock()
        self._held_until = -math.inf
        self.sync()

    def hold(self) -> None:
        """Subscribe now, and stay subscribed a while (a learning request: the core enters
        LEARNING only when it is accepted); wait up to ``BURST_START_WAIT_S`` for a first
        burst. A plant that sends none (a HIL device may not) is flown on the step ends."""
        self._held_until = self.clock() + BURST_START_WAIT_S + 1.0
        self.sync(True)
        with self._cv:
            self._cv.wait_for(lambda: self._latest is not None, BURST_START_WAIT_S)

    def sync(self, want: bool | None = None) -> None:
        """Hold the subscription while bursts are wanted, else drop it."""
        with self._lock:
            if want is None:
                want = self.wanted() or self.clock() < self._held_until
            if want and self._sub is None:
                self._sub = self.bus.subscribe(self.key, self._on_sample)
            elif not want and self._sub is not None:
                handle, self._sub = self._sub, None
                handle.close()
                with self._cv:  # a later subscription starts from nothing seen
                    self._latest = None
                    self._seen = False

    def for_step(self, step: int) -> Burst | None:
        """The burst of ``step``, waiting up to ``BURST_WAIT_S`` for it (see the module)."""
        if self._sub is None:  # not subscribed: none will come (and none is waited for)
            return None
        with self._cv:
            b = self._latest
            if (b is None or b.header.step != step) and self._seen:
                self._cv.wait_for(lambda: (self._latest is not None
                                           and self._latest.header.step >= step),
                                  BURST_WAIT_S)
                b = self._latest
        if b is None or b.header.step != step:
            if self._seen:
                self.missed += 1
            return None
        self._seen = True
        return burst_from_view(b)

    def _on_sample(self, _key: str, payload: bytes) -> None:
        view = self.drops.decode_floats(payload, SensorBurst)
        if view is not None and self._sub is not None:  # not one in flight at unsubscribe
            with self._cv:
                self._latest = view  # only the newest matters: one per step
                self._cv.notify_all()
