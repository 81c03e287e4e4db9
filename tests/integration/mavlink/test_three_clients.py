"""MAVSDK (API link), MAVProxy (GCS link) and a pymavlink script (TCP) connected at once."""

import threading
import time

import pytest
from pymavlink import mavutil

from .conftest import connect_pymavlink, run_demo, run_mavsdk_client, wait_heartbeat_from
from .mavproxy_session import MavproxySession

pytestmark = [pytest.mark.integration, pytest.mark.timeout(150)]
INSTANCE = 52


def test_three_clients_at_once(tmp_path):
    with run_demo(INSTANCE, tmp_path) as demo:
        mp = MavproxySession(f"udpin:127.0.0.1:{demo.udp('gcs').peer_port}", str(tmp_path))
        script = connect_pymavlink(f"tcp:127.0.0.1:{demo.tcp_port}", sysid=252)
        mavsdk_result: dict = {}
        t = threading.Thread(target=lambda: mavsdk_result.update(
            run_mavsdk_client(demo.udp("api").peer_port, 22.4, 3.0)))
        try:
            assert wait_heartbeat_from(script, demo.sysid)
            assert mp.wait_for("online system", 15) is not None, mp.output()
            t.start()
            hb_times, ack_results = [], []
            deadline = time.monotonic() + 8.0
            next_cmd = time.monotonic()
            while time.monotonic() < deadline:
                if time.monotonic() >= next_cmd:
                    script.mav.command_long_send(
                        demo.sysid, 1, mavutil.mavlink.MAV_CMD_REQUEST_MESSAGE, 0,
                        mavutil.mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0)
                    next_cmd += 1.0
                m = script.recv_match(type=["HEARTBEAT", "COMMAND_ACK"], blocking=True,
                                      timeout=0.2)
                if m is None or m.get_srcSystem() != demo.sysid:
                    continue
                if m.get_type() == "HEARTBEAT":
                    hb_times.append(time.monotonic())
                elif m.target_system == 252:
                    ack_results.append(m.result)
            mp.send("setspeed 22")
            assert mp.wait_for("DO_CHANGE_SPEED: ACCEPTED", 5) is not None, mp.output()
            t.join(80)
        finally:
            script.close()
            mp.close()
    assert mavsdk_result.get("set_speed_ok"), mavsdk_result
    assert mavsdk_result["n_params"] > 0
    assert len(ack_results) >= 7 and set(ack_results) == {mavutil.mavlink.MAV_RESULT_ACCEPTED}
    gaps = [b - a for a, b in zip(hb_times, hb_times[1:], strict=False)]
    assert len(hb_times) >= 7 and max(gaps) < 1.5
