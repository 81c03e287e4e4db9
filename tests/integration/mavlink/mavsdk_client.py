"""A MAVSDK-Python 4.x session against the endpoint; prints one JSON line of findings.

Run as ``python -m tests.integration.mavlink.mavsdk_client PORT [SPEED_M_S]``; a subprocess
keeps the in-process MAVSDK library (its threads and its UDP port) out of the test process.
"""

from __future__ import annotations

import asyncio
import json
import sys
import time


async def session(port: int, speed_m_s: float, hold_s: float) -> dict:
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.info import InfoAsync
    from mavsdk.asyncio.plugins.param import ParamAsync
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

    out: dict = {}
    cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(cfg) as m:
        await m.add_any_connection(f"udpin://127.0.0.1:{port}")
        t0 = time.monotonic()
        system = await m.first_autopilot(timeout_s=10.0)
        out["connected"] = system is not None
        if system is None:
            return out
        out["connect_s"] = time.monotonic() - t0
        out["system_id"] = await system.get_system_id()
        v = await InfoAsync(system).get_version()
        out["version"] = [v.flight_sw_major, v.flight_sw_minor, v.flight_sw_patch]
        tel = TelemetryAsync(system)
        async for fm in tel.subscribe_fixedwing_metrics():
            out["airspeed_before_m_s"] = fm.airspeed_m_s
            break
        t0 = time.monotonic()
        params = await ParamAsync(system).get_all_params()
        out["param_download_s"] = time.monotonic() - t0
        out["n_params"] = len(params.int_params) + len(params.float_params)
        out["as_cruise"] = next((p.value for p in params.float_params if p.name == "AS_CRUISE"),
                                None)
        t0 = time.monotonic()
        try:
            await ActionAsync(system).set_current_speed(speed_m_s)
            out["set_speed_ok"] = True
        except Exception as exc:  # noqa: BLE001 - report the MAVSDK error text
            out["set_speed_ok"] = False
            out["set_speed_error"] = str(exc)
        out["set_speed_s"] = time.monotonic() - t0
        deadline = time.monotonic() + hold_s
        airspeed = None
        async for fm in tel.subscribe_fixedwing_metrics():
            airspeed = fm.airspeed_m_s
            if time.monotonic() > deadline:
                break
        out["airspeed_after_m_s"] = airspeed
        out["still_connected"] = await system.is_connected()
    return out


def main(argv: list[str]) -> int:
    port = int(argv[0])
    speed = float(argv[1]) if len(argv) > 1 else 25.0
    hold = float(argv[2]) if len(argv) > 2 else 4.0
    result = asyncio.run(asyncio.wait_for(session(port, speed, hold), 60))
    print("RESULT " + json.dumps(result), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
