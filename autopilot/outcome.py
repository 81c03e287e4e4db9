"""The outcome of a request to the autopilot: accepted, or refused with a reason.

One type for every layer: the mode machine and the core return it, the MAVLink endpoint
maps it to MAV_RESULT (ACCEPTED, DENIED, TEMPORARILY_REJECTED) and puts the reason in a
STATUSTEXT, so reasons should fit in 50 bytes.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass


class Result(enum.Enum):
    ACCEPTED = "accepted"
    DENIED = "denied"
    TEMPORARILY_REJECTED = "temporarily-rejected"


@dataclass(frozen=True)
class Outcome:
    """Result of a request, with a human-readable reason (<= 50 bytes is best)."""

    result: Result
    reason: str = ""

    @property
    def accepted(self) -> bool:
        return self.result is Result.ACCEPTED

    @classmethod
    def ok(cls, reason: str = "") -> Outcome:
        return cls(Result.ACCEPTED, reason)

    @classmethod
    def denied(cls, reason: str) -> Outcome:
        return cls(Result.DENIED, reason)

    @classmethod
    def busy(cls, reason: str) -> Outcome:
        """Refused for now; the same request may succeed later."""
        return cls(Result.TEMPORARILY_REJECTED, reason)
