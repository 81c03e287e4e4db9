"""``python -m autopilot sitl``: the whole emulator on loopback, no external services.

Starts the plant as its own process (``python -m plant_sim run``, real time,
listening for zenoh on 127.0.0.1), runs the autopilot in this process
connected to it, with MAVLink on the default links, and prints how to connect
ground-station tools. Ctrl-C stops both (the plant by its PID); if this process is
killed outright, the plant gets SIGTERM from the kernel (Linux).
"""

from __future__ import annotations

import subprocess
import sys

from hfa_bus.stopping import die_with_parent

PLANT_STOP_S = 1.5
"""How long the emulator waits for its plant after SIGTERM before killing it."""
CONNECT_HELP = """\
HFA SITL is running (vehicle {vehicle}, algorithm {algorithm}). Connect with:
  gcs tools : python -m gcs_tools watch            (or: setpoint 22 / learn / params list)
  MAVProxy  : mavproxy.py --master=udpin:127.0.0.1:14550
              (or --master=tcp:127.0.0.1:{tcp}); then: setspeed 22, mode AUTOTUNE
  MAVSDK    : System(); connect(system_address="udpin://0.0.0.0:14540")
  QGC       : listens on UDP 14550 by default (the autopilot sends there); or TCP 127.0.0.1:{tcp}
Ctrl-C to stop."""


def run_sitl(args, serve, install_stop_signals) -> int:
    """Start the plant child, then ``serve(args, zenoh_config, stops)`` the autopilot here;
    the stop handlers are installed first, so a signal at any moment stops both."""
    from hfa_bus import ZenohConfig

    stops = install_stop_signals()

    endpoint = f"tcp/127.0.0.1:{args.zenoh_port}"
    algorithm = args.algorithm or 1
    args.algorithm = algorithm  # plant sensors and learner must agree
    measurement = args.measurement or ("full" if algorithm == 1 else "output")
    plant_cmd = [sys.executable, "-m", "plant_sim", "run", "--vehicle", args.vehicle,
                 "--sync", "realtime", "--measurement", measurement, "--speed", str(args.speed),
                 "--listen", endpoint]
    plant = subprocess.Popen(plant_cmd, preexec_fn=die_with_parent
                             if sys.platform.startswith("linux") else None)
    # On a stop signal the plant is told at once, so the two stop side by side (the
    # emulator must be gone within 2 s, and each takes a few tenths under load).
    stops.add(plant.terminate)
    print(CONNECT_HELP.format(vehicle=args.vehicle, algorithm=algorithm,
                              tcp=5760 + 10 * args.instance), flush=True)
    try:
        return serve(args, ZenohConfig(connect=(endpoint,)), stops)
    finally:
        plant.terminate()
        try:
            # A plant stops in about 0.1 s; one that takes longer than this is stuck, and
            # the emulator as a whole must be gone within 2 s of the signal (issue 12).
            plant.wait(timeout=PLANT_STOP_S)
        except subprocess.TimeoutExpired:
            plant.kill()
            plant.wait()
