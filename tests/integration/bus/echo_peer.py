"""The second process of the bus integration tests: answers each Sensors with a command.

``python -m tests.integration.bus.echo_peer --vehicle V --mode peer --connect EP``
declares the autopilot liveliness token, echoes every ``Sensors`` as an
``ActuatorCommand`` for the same step (thrust_n = airspeed_m_s, so values are
checked end to end), prints ``ready`` and runs until stdin closes or 60 s pass.
"""

from __future__ import annotations

import argparse
import os
import sys
import threading

from hfa_bus import (
    ActuatorCommand,
    Delivery,
    Keys,
    Sensors,
    ZenohConfig,
    open_with_retry,
    publish_message,
    subscribe_messages,
)


def answer(msg: Sensors) -> ActuatorCommand:
    """The command the echo peer sends for ``msg``."""
    return ActuatorCommand(step=msg.step, time_ns=msg.time_ns, thrust_n=msg.airspeed_m_s,
                           delta_ac_rad=msg.alpha_rad, delta_ao_rad=msg.theta_rad,
                           delta_ec_rad=msg.q_rad_s, delta_eo_rad=msg.eta_rad)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--vehicle", required=True)
    p.add_argument("--mode", default="peer")
    p.add_argument("--connect", action="append", default=[])
    p.add_argument("--listen", action="append", default=[])
    p.add_argument("--realtime", action="store_true")
    args = p.parse_args(argv)
    guard = threading.Timer(60.0, lambda: os._exit(3))  # bounded even if the test forgets us
    guard.daemon = True
    guard.start()
    delivery = Delivery.REALTIME if args.realtime else Delivery.LOCKSTEP
    bus = open_with_retry(ZenohConfig(mode=args.mode, connect=args.connect, listen=args.listen),
                          10.0, delivery=delivery)
    keys = Keys(args.vehicle)
    subscribe_messages(bus, keys.sensors, Sensors,
                       lambda msg: publish_message(bus, keys, answer(msg)))
    bus.declare_liveliness(keys.alive_autopilot)
    print("ready", flush=True)
    sys.stdin.read()
    bus.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
