"""STATUSTEXT events derived from snapshot changes (pure: previous and current in, texts out)."""

from __future__ import annotations

import math

from autopilot.mavlink.codec import mavlink
from autopilot.mavlink.vehicle import VehicleSnapshot
from autopilot.parameters import LearningStatus

INFO = mavlink.MAV_SEVERITY_INFO
NOTICE = mavlink.MAV_SEVERITY_NOTICE
WARNING = mavlink.MAV_SEVERITY_WARNING
CRITICAL = mavlink.MAV_SEVERITY_CRITICAL

_PHASE_TEXT = {
    LearningStatus.IDLE: "Learning idle",
    LearningStatus.WAITING_STEADY: "Learning: waiting for steady flight",
    LearningStatus.EXCITING: "Learning: exciting and recording",
    LearningStatus.SOLVING: "Learning: solving",
    LearningStatus.APPLIED: "Learning done: gain applied",
    LearningStatus.REJECTED: "Learning done: gain rejected",
}


def changes(prev: VehicleSnapshot | None, cur: VehicleSnapshot) -> list[tuple[int, str]]:
    """(severity, text) for every user-visible change from ``prev`` to ``cur``."""
    if prev is None:
        return []
    out: list[tuple[int, str]] = []
    if cur.plant_connected != prev.plant_connected:
        out.append((INFO, "Plant link up") if cur.plant_connected
                   else (CRITICAL, "Plant link lost"))
    if cur.failsafe != prev.failsafe:
        out.append((CRITICAL, "Failsafe: holding safe command") if cur.failsafe
                   else (INFO, "Failsafe cleared"))
    if cur.mode != prev.mode:
        out.append((INFO, f"Mode {cur.mode.name}"))
    sp, psp = cur.airspeed_setpoint_m_s, prev.airspeed_setpoint_m_s
    if math.isfinite(sp) and (not math.isfinite(psp) or abs(sp - psp) > 1e-6):
        out.append((INFO, f"Airspeed setpoint {sp:.2f} m/s"))
    if cur.learning_phase != prev.learning_phase:
        sev = WARNING if cur.learning_phase is LearningStatus.REJECTED else NOTICE
        out.append((sev, _PHASE_TEXT[cur.learning_phase]))
    if cur.learning_result_text and cur.learning_result_text != prev.learning_result_text:
        sev = WARNING if cur.learning_phase is LearningStatus.REJECTED else NOTICE
        out.append((sev, cur.learning_result_text))
    return out
