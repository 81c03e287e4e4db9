"""MAVLink 2 signing, opt-in with a key file: unsigned commands are refused while telemetry
still flows; a pymavlink client with the key is obeyed."""

import pytest
from pymavlink import mavutil

from .conftest import connect_pymavlink, run_demo, wait_heartbeat_from, wait_msg

pytestmark = [pytest.mark.integration, pytest.mark.timeout(90)]
INSTANCE = 56
KEY = bytes(range(1, 33))


def _carries_signature(msg) -> bool:
    # a client without the key does not verify, but the frame's incompat flag shows the signature
    return bool(msg.get_msgbuf()[2] & mavutil.mavlink.MAVLINK_IFLAG_SIGNED)


def _speed(m, sysid, v):
    m.mav.command_long_send(sysid, 1, mavutil.mavlink.MAV_CMD_DO_CHANGE_SPEED, 0,
                            0, v, 0, 0, 0, 0, 0)
    return wait_msg(m, "COMMAND_ACK", 2.0, lambda a: a.command == 178)


def test_signing_refuses_unsigned_commands_and_obeys_signed_ones(tmp_path):
    keyfile = tmp_path / "key"
    keyfile.write_text(KEY.hex())
    with run_demo(INSTANCE, tmp_path, "--signing-key", str(keyfile)) as demo:
        port = demo.udp("gcs").peer_port
        m = connect_pymavlink(f"udpin:127.0.0.1:{port}")
        try:
            hb = wait_heartbeat_from(m, demo.sysid)
            assert hb is not None and _carries_signature(hb)  # telemetry flows, signed
            ack = _speed(m, demo.sysid, 22.0)
            assert ack is not None and ack.result == mavutil.mavlink.MAV_RESULT_DENIED
            assert wait_msg(m, "VFR_HUD", 2.0) is not None  # still streaming
            m.setup_signing(KEY, sign_outgoing=True)
            ack = _speed(m, demo.sysid, 22.0)
            assert ack is not None and ack.result == mavutil.mavlink.MAV_RESULT_ACCEPTED
            sp = wait_msg(m, "NAMED_VALUE_FLOAT", 3.0,
                          lambda n: n.name == "AS_SP" and n.value == 22.0)
            assert sp is not None and sp.get_signed()
        finally:
            m.close()


def test_bad_key_file_is_a_clear_error(tmp_path):
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-m", "autopilot.mavlink.demo", "--signing-key",
                        str(tmp_path / "missing"), "--duration-s", "1"],
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 2 and "cannot read signing key" in r.stderr
