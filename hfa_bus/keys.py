"""Key expressions of the bus: ``hfa/<vehicle>/@v<major>/<topic>``.

The ``@v1`` chunk is verbatim in zenoh terms: wildcards never match it, so a
``hfa/*/**`` subscriber does not mix layout majors by accident. Topics come
from the message definitions (:mod:`hfa_bus.messages`); liveliness tokens live
under ``.../alive/<role>``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import cached_property
from typing import Any

from hfa_bus.messages import (
    LAYOUT_MAJOR,
    ActuatorCommand,
    AutopilotStatus,
    GroundTruth,
    PlantStatus,
    SensorBurst,
    Sensors,
    SimControl,
    SimSensors,
    spec,
)

ROOT = "hfa"
VERSION_CHUNK = f"@v{LAYOUT_MAJOR}"
ROLE_PLANT = "plant"
ROLE_AUTOPILOT = "autopilot"

_VEHICLE_RE = re.compile(r"[a-z0-9][a-z0-9_-]{0,31}")


class InvalidVehicleName(ValueError):
    """A vehicle name that cannot be a single key-expression chunk."""


def validate_vehicle(name: str) -> str:
    """Return ``name`` if it is a valid vehicle name, else raise :class:`InvalidVehicleName`.

    Valid: 1 to 32 characters from ``a-z 0-9 _ -``, starting with a letter or digit,
    so it is one chunk with no wildcard (``*``), verbatim (``@``) or special
    (``$ # ? /``) characters.
    """
    if not isinstance(name, str) or not _VEHICLE_RE.fullmatch(name):
        raise InvalidVehicleName(
            f"invalid vehicle name {name!r}: use 1-32 characters a-z 0-9 _ -, "
            "starting with a letter or digit")
    return name


@dataclass(frozen=True)
class Keys:
    """All key expressions of one vehicle (each built once: they are on every publish).

    >>> Keys("vfa1").sensors
    'hfa/vfa1/@v1/sensors'
    """

    vehicle: str

    def __post_init__(self) -> None:
        validate_vehicle(self.vehicle)

    @cached_property
    def prefix(self) -> str:
        """``hfa/<vehicle>/@v<major>``."""
        return f"{ROOT}/{self.vehicle}/{VERSION_CHUNK}"

    def topic(self, message: Any) -> str:
        """The key a message class (or instance) is published on."""
        return f"{self.prefix}/{spec(message).key_suffix}"

    @cached_property
    def sensors(self) -> str:
        return self.topic(Sensors)

    @cached_property
    def sensor_burst(self) -> str:
        return self.topic(SensorBurst)

    @cached_property
    def actuator_cmd(self) -> str:
        return self.topic(ActuatorCommand)

    @cached_property
    def plant_status(self) -> str:
        return self.topic(PlantStatus)

    @cached_property
    def ground_truth(self) -> str:
        return self.topic(GroundTruth)

    @cached_property
    def sim_control(self) -> str:
        return self.topic(SimControl)

    @cached_property
    def sim_sensors(self) -> str:
        return self.topic(SimSensors)

    @cached_property
    def autopilot_status(self) -> str:
        return self.topic(AutopilotStatus)

    def alive(self, role: str) -> str:
        """Liveliness token of ``role`` (``plant``, ``autopilot``, or a tool's own name)."""
        validate_vehicle(role)  # same rules: one plain chunk
        return f"{self.prefix}/alive/{role}"

    @property
    def alive_plant(self) -> str:
        return self.alive(ROLE_PLANT)

    @property
    def alive_autopilot(self) -> str:
        return self.alive(ROLE_AUTOPILOT)

    @property
    def alive_any(self) -> str:
        """Wildcard matching every liveliness token of this vehicle."""
        return f"{self.prefix}/alive/*"
