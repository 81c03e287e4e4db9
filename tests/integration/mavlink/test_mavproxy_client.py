"""MAVProxy 1.8.75 in a scripted session: connects, downloads params without the FTP delay,
``setspeed`` and a mode change, with a pymavlink observer on TCP checking the effect."""

import pytest

from autopilot.parameters import PARAMETERS

from .conftest import connect_pymavlink, run_demo, wait_msg
from .mavproxy_session import MavproxySession

pytestmark = [pytest.mark.integration, pytest.mark.timeout(120)]
INSTANCE = 38


def test_mavproxy_session(tmp_path):
    with run_demo(INSTANCE, tmp_path) as demo:
        mp = MavproxySession(f"udpin:127.0.0.1:{demo.udp('gcs').peer_port}", str(tmp_path))
        observer = connect_pymavlink(f"tcp:127.0.0.1:{demo.tcp_port}", sysid=251)
        try:
            t_online = mp.wait_for("online system", 15)
            assert t_online is not None, mp.output()
            t_params = mp.wait_for(f"Received {len(PARAMETERS)} parameters", 10)
            assert t_params is not None, mp.output()
            # the MAVFTP attempt is NAK'd at once: no ~11 s fallback delay
            assert t_params - t_online < 4.0, mp.output()
            assert "fence breach" not in mp.output().lower()

            mp.send("setspeed 22")
            assert mp.wait_for("DO_CHANGE_SPEED: ACCEPTED", 5) is not None, mp.output()
            sp = wait_msg(observer, "NAMED_VALUE_FLOAT", 5,
                          lambda m: m.name == "AS_SP" and abs(m.value - 22.0) < 1e-3)
            assert sp is not None

            mp.send("mode MANUAL")
            assert mp.wait_for("DO_SET_MODE: ACCEPTED", 5) is not None, mp.output()
            hb = wait_msg(observer, "HEARTBEAT", 4, lambda h: h.custom_mode == 0)
            assert hb is not None

            mp.send("param set AS_MAX 99")  # out of bounds: refused, value echoed unchanged
            assert mp.wait_for("AS_MAX: 99 outside", 5) is not None, mp.output()
            observer.param_fetch_one("AS_MAX")
            pv = wait_msg(observer, "PARAM_VALUE", 3, lambda p: p.param_id == "AS_MAX")
            assert pv.param_value == 22.5  # the default
        finally:
            observer.close()
            mp.close()
