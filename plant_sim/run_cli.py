"""``python -m plant_sim run``: the plant service on zenoh.

Every option has an environment-variable default (``HFA_*``), so a
docker-compose file configures the service without a command line.
"""

from __future__ import annotations

import argparse
import logging
import math
import os
import sys

from hfa_bus import MeasurementMode, PlantModel, SyncMode, ZenohConfig, open_with_retry
from plant_sim.core import PlantConfig
from plant_sim.params import Variant

_SYNC = {"lockstep": SyncMode.LOCKSTEP, "realtime": SyncMode.REALTIME}
_MODEL = {"nonlinear": PlantModel.NONLINEAR, "linear": PlantModel.LINEAR}
_MEAS = {"full": MeasurementMode.FULL_STATE, "output": MeasurementMode.OUTPUT_ONLY}


def add_run_arguments(p: argparse.ArgumentParser) -> None:
    env = os.environ.get
    p.add_argument("--vehicle", default=env("HFA_VEHICLE", "vfa1"))
    p.add_argument("--sync", choices=sorted(_SYNC), default=env("HFA_SYNC", "lockstep"))
    p.add_argument("--model", choices=sorted(_MODEL), default=env("HFA_PLANT_MODEL", "nonlinear"))
    p.add_argument("--measurement", choices=sorted(_MEAS),
                   default=env("HFA_MEASUREMENT", "full"),
                   help="full: x_p and its derivative (Algorithm 1); output: V only")
    p.add_argument("--variant", default=env("HFA_VARIANT", "sim-vfa"))
    p.add_argument("--eta-deg", type=float, default=float(env("HFA_ETA_DEG", "5")))
    p.add_argument("--sensor-hz", type=float, default=float(env("HFA_SENSOR_HZ", "100")))
    p.add_argument("--physics-step", type=float, default=float(env("HFA_PHYSICS_STEP", "0.0025")),
                   help="physics step in s (a divisor of the sensor period)")
    p.add_argument("--speed", type=float, default=float(env("HFA_SPEED", "1")),
                   help="real time only: sim time per wall time")
    p.add_argument("--sensors", default=env("HFA_SENSORS", "ideal"),
                   help="sensor set: ideal (exact, every derivative) or typical (noisy; "
                        "alpha', q', eta_dot' not measured): plant_sim/sensors.py")
    p.add_argument("--sensor-scale", type=float,
                   default=float(env("HFA_SENSOR_SCALE", "1")),
                   help="multiplies the set's noise std and bias (1/100 of typical: 0.01)")
    p.add_argument("--noise-airspeed", type=float, default=0.0, help="sensor noise std, m/s")
    p.add_argument("--noise-angle", type=float, default=0.0, help="sensor noise std, rad")
    p.add_argument("--noise-rate", type=float, default=0.0, help="sensor noise std, rad/s")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--zenoh-mode", default=env("HFA_ZENOH_MODE", "peer"))
    p.add_argument("--connect", default=env("HFA_ZENOH_CONNECT", ""),
                   help="comma-separated zenoh endpoints to connect to")
    p.add_argument("--listen", default=env("HFA_ZENOH_LISTEN", ""),
                   help="comma-separated zenoh endpoints to listen on")


def _endpoints(text: str) -> tuple[str, ...]:
    return tuple(e.strip() for e in text.split(",") if e.strip())


def config_from_args(args) -> PlantConfig:
    """A validated ``PlantConfig`` (``ValueError`` with a one-line reason otherwise)."""
    if not (math.isfinite(args.sensor_hz) and args.sensor_hz > 0):
        raise ValueError(f"sensor rate must be positive, got {args.sensor_hz}")
    return PlantConfig(
        vehicle=args.vehicle, sync=_SYNC[args.sync], model=_MODEL[args.model],
        measurement=_MEAS[args.measurement], variant=Variant.parse(args.variant),
        eta0_rad=math.radians(args.eta_deg), sensor_period_s=1.0 / args.sensor_hz,
        physics_step_s=args.physics_step, speed_factor=args.speed,
        noise_airspeed_m_s=args.noise_airspeed, noise_angle_rad=args.noise_angle,
        noise_rate_rad_s=args.noise_rate, seed=args.seed, sensor_set=args.sensors,
        sensor_scale=args.sensor_scale)


def run(args) -> int:
    from hfa_bus import BusOpenError, InvalidVehicleName, ZenohBus
    from hfa_bus.stopping import SERVICE_EXIT_AFTER_S, StopSignals

    try:
        config = config_from_args(args)
        zconf = ZenohConfig(mode=args.zenoh_mode, connect=_endpoints(args.connect),
                            listen=_endpoints(args.listen))
    except (ValueError, InvalidVehicleName) as exc:
        print(f"python -m plant_sim run: error: {exc}", file=sys.stderr)
        return 2
    # Before anything slow: a signal during start-up (the bus may wait for a router) must
    # stop us too. Left installed until the process exits, so a late signal never meets
    # Python's default handlers (KeyboardInterrupt in the middle of the cleanup).
    stops = StopSignals(exit_after_s=SERVICE_EXIT_AFTER_S, prog="python -m plant_sim run")
    stops.install()
    from plant_sim.service import PlantService

    logging.basicConfig(level=logging.INFO, format="%(asctime)s plant %(levelname)s %(message)s")
    try:
        bus: ZenohBus = open_with_retry(zconf, timeout_s=30.0,
                                        should_stop=lambda: stops.requested)
    except BusOpenError as exc:
        print(f"python -m plant_sim run: {exc}", file=sys.stderr)
        return 1
    try:
        service = PlantService(bus, config)
    except BaseException:
        bus.close()
        raise
    stops.add(service.stop)  # from the watcher thread, never from the handler
    print(f"plant {config.vehicle}: {args.sync}, {args.model}, {args.measurement} sensors at "
          f"{args.sensor_hz:g} Hz ({config.sensors().name}), eta0 = {args.eta_deg:g} deg",
          flush=True)
    try:
        service.run()
    finally:
        service.close()
        bus.close()
    return 0
