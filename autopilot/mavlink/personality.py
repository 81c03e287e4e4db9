"""Who the endpoint says it is: the ArduPlane personality (the default and only one for now).

ArduPilot identity (MAV_AUTOPILOT_ARDUPILOTMEGA, MAV_TYPE_FIXED_WING) is the one for which
pymavlink, MAVProxy and QGC show real mode names (mavlink-contract.md). Modes use ArduPlane's
custom_mode numbers: MANUAL 0, AUTOTUNE 8, GUIDED 15. Parameters use C-cast float encoding.
"""

from __future__ import annotations

from dataclasses import dataclass

from autopilot.mavlink.codec import mavlink
from autopilot.mavlink.vehicle import Mode, VehicleSnapshot


@dataclass(frozen=True)
class Personality:
    autopilot: int
    vehicle_type: int
    mode_numbers: dict[Mode, int]
    capabilities: int
    flight_sw_version: int
    vendor_id: int
    product_id: int

    def custom_mode(self, mode: Mode) -> int:
        return self.mode_numbers[mode]

    def mode_from_number(self, number: int) -> Mode | None:
        for mode, n in self.mode_numbers.items():
            if n == number:
                return mode
        return None

    def base_mode(self, snap: VehicleSnapshot) -> int:
        """CUSTOM_MODE_ENABLED always; ARMED while flying (the simulated plane is airborne)."""
        flags = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if snap.plant_connected:
            flags |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        if snap.mode is Mode.MANUAL:
            flags |= mavlink.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
        else:
            flags |= mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED | mavlink.MAV_MODE_FLAG_GUIDED_ENABLED
        return flags

    def system_status(self, snap: VehicleSnapshot) -> int:
        if snap.failsafe:
            return mavlink.MAV_STATE_CRITICAL
        return mavlink.MAV_STATE_ACTIVE if snap.plant_connected else mavlink.MAV_STATE_STANDBY


ARDUPLANE = Personality(
    autopilot=mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,
    vehicle_type=mavlink.MAV_TYPE_FIXED_WING,
    mode_numbers={Mode.MANUAL: 0, Mode.AUTOTUNE: 8, Mode.GUIDED: 15},
    # Only what is implemented: MAVLink 2, COMMAND_INT, MISSION_INT (empty mission), C-cast params.
    capabilities=(mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
                  | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                  | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT
                  | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST),
    # version 0.1.0, FIRMWARE_VERSION_TYPE_DEV (0) in the low byte: major<<24 | minor<<16 | patch<<8
    flight_sw_version=(0 << 24) | (1 << 16) | (0 << 8) | mavlink.FIRMWARE_VERSION_TYPE_DEV,
    vendor_id=0x4846,  # "HF"
    product_id=0x0001,
)

UID_BASE = 0x4846_4153_0000_0000  # "HFAS" in the high bytes; the system id is added


def autopilot_version(p: Personality, system_id: int) -> mavlink.MAVLink_autopilot_version_message:
    """AUTOPILOT_VERSION with a fixed non-zero uid per system id."""
    return mavlink.MAVLink_autopilot_version_message(
        p.capabilities, p.flight_sw_version, 0, 0, 0, b"hfasitl\0", b"\0" * 8, b"\0" * 8,
        p.vendor_id, p.product_id, UID_BASE + system_id, [0] * 18)
