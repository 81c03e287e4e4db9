"""A deliberately broken device for the conformance tests (run as a child process).

It announces 100 Hz real time in PlantStatus and holds the plant's liveliness token,
but publishes Sensors at ``--rate-hz`` and, with ``--version-major 2``, stamps its
payloads with layout 2.0 while still using the ``@v1`` key.

    python tests/integration/hil/broken_device.py --vehicle X --listen EP --rate-hz 50
"""

from __future__ import annotations

import argparse
import struct
import time

from hfa_bus import Delivery, Keys, ZenohBus, ZenohConfig, encode
from hfa_bus.hil.device_template import BridgeConfig, BridgeCore, LagDevice


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--vehicle", required=True)
    p.add_argument("--listen", required=True)
    p.add_argument("--rate-hz", type=float, default=100.0)
    p.add_argument("--version-major", type=int, default=1)
    p.add_argument("--seconds", type=float, default=20.0)
    args = p.parse_args()
    keys = Keys(args.vehicle)
    core = BridgeCore(BridgeConfig(vehicle=args.vehicle, sensor_hz=100.0))  # announces 100 Hz
    device = LagDevice()
    with ZenohBus.open(ZenohConfig(listen=(args.listen,))) as bus:
        bus.declare_liveliness(keys.alive_plant)
        print("ready", flush=True)
        start = next_status = time.monotonic()
        while time.monotonic() - start < args.seconds:
            data = bytearray(encode(core.sensors(device.read())))
            struct.pack_into("<H", data, 4, args.version_major * 256)
            bus.publish(keys.sensors, bytes(data), delivery=Delivery.REALTIME)
            if time.monotonic() >= next_status:
                bus.publish(keys.plant_status, encode(core.status()))
                next_status += 0.5
            core.step += 1
            time.sleep(1.0 / args.rate_hz)


if __name__ == "__main__":
    main()
