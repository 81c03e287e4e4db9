"""The long-running entry points of the project, as the stopping tests start them.

Each runs on loopback only, on ports of its own: zenoh endpoints on free TCP ports, MAVLink
instances 176 (``autopilot run``) and 178 (``autopilot sitl``), which share no port with any
other test instance (N and N+1, N+10, N+11, N+29, N+30, N+40 collide). A vehicle name of its
own keeps its keys apart from anything else on the machine.
"""

from __future__ import annotations

import socket
from dataclasses import dataclass
from pathlib import Path

AUTOPILOT_INSTANCE = 176
SITL_INSTANCE = 178
NAMES = ("plant run", "autopilot run", "autopilot sitl", "router", "hil record",
         "hil replay", "hil device")


@dataclass(frozen=True)
class EntryPoint:
    name: str
    argv: tuple[str, ...]
    """Arguments after ``python``: ``-m MODULE ...``."""
    ready: str
    """A line of its output that says it is up (handlers installed, loop running)."""
    children: int = 0
    """How many child processes it runs while up."""
    clean_rc: int = 0
    """Its exit status after a clean stop (the recorder exits 1 when it heard nothing)."""
    done: str = ""
    """A line of its output that only a clean stop prints (empty: none to check)."""


def free_tcp_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def write_replay_recording(path: Path, seconds: float = 600.0) -> Path:
    """A synthetic 100 Hz recording of ``Sensors``, long enough never to run out in a test."""
    from hfa_bus import encode
    from hfa_bus.hil.recording import make_record, write_recording
    from hfa_bus.messages import Sensors
    from tests.unit.hil.test_conformance import PERIOD_NS, sensors, status

    template = encode(sensors(0))
    records = [make_record(0, type(status()), encode(status()))]
    # Re-encoding 60,000 messages costs seconds; the replay only needs valid bytes, so most
    # records repeat one payload (the replay does not check steps).
    records += [make_record(i * PERIOD_NS, Sensors, template if i % 100 else
                            encode(sensors(i))) for i in range(int(seconds * 100))]
    with open(path, "wb") as f:
        write_recording(f, records)
    return path


def entry_point(name: str, tmp: Path, recording: Path | None = None) -> EntryPoint:
    """``name`` (one of ``NAMES``) configured to run in ``tmp``."""
    ep = f"tcp/127.0.0.1:{free_tcp_port()}"
    vehicle = "stoptest"
    if name == "plant run":
        return EntryPoint(name, ("-m", "plant_sim", "run", "--sync", "realtime", "--vehicle",
                                 vehicle, "--listen", ep), f"plant {vehicle}:")
    if name == "autopilot run":
        return EntryPoint(name, ("-m", "autopilot", "run", "--vehicle", vehicle, "--connect", ep,
                                 "--instance", str(AUTOPILOT_INSTANCE), "--state-dir",
                                 str(tmp / "state-run")), "tcp   listening")
    if name == "autopilot sitl":
        return EntryPoint(name, ("-m", "autopilot", "sitl", "--vehicle", vehicle,
                                 "--zenoh-port", str(free_tcp_port()), "--instance",
                                 str(SITL_INSTANCE), "--state-dir", str(tmp / "state-sitl")),
                          "tcp   listening", children=1)
    if name == "router":
        return EntryPoint(name, ("-m", "hfa_bus", "router", "--listen", ep),
                          "router listening")
    if name == "hil record":
        return EntryPoint(name, ("-m", "hfa_bus.hil", "record", "--vehicle", vehicle,
                                 "--seconds", "3600", "--out", str(tmp / "rec.hfar"),
                                 "--listen", ep), "recording", clean_rc=1,
                          done="recorded 0 Sensors")
    if name == "hil replay":
        if recording is None:
            recording = write_replay_recording(tmp / "replay.hfar")
        return EntryPoint(name, ("-m", "hfa_bus.hil", "replay", "--in", str(recording),
                                 "--vehicle", vehicle, "--listen", ep), "replaying",
                          done="published")
    if name == "hil device":
        return EntryPoint(name, ("-m", "hfa_bus.hil", "device", "--vehicle", vehicle,
                                 "--listen", ep), "device template on")
    raise ValueError(f"unknown entry point {name!r}")
