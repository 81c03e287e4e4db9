"""Issue 12, item 3: MAVLink 2 signing end to end on the whole emulator (``python -m autopilot
sitl --signing-key FILE``).

Without the key (pymavlink, ``gcs_tools`` with no ``--signing-key``, MAVProxy before its
``signing key``) every command is DENIED and parameter writes are ignored, while telemetry
keeps flowing to them; ``gcs_tools learn`` and ``setpoint`` with ``--signing-key`` work, and so
does MAVProxy once given the passphrase, by ``signing key`` or ``~/.mavproxy/signing.keys``
(the set-up of docs/flying.md). The key, its hex and the
passphrase appear in no log, output, state file or tlog of ours.
"""

from __future__ import annotations

import hashlib
import secrets
import subprocess
import sys
import time

import pytest
from pymavlink import mavutil

from hfa_harness.system import REPO, Process, free_tcp_port, wait_for

from ..mavlink.conftest import connect_pymavlink, wait_heartbeat_from, wait_msg
from ..mavlink.mavproxy_session import MavproxySession

pytestmark = [pytest.mark.integration, pytest.mark.timeout(420)]
INSTANCE = 180  # no port shared with any other test instance (N+1, N+10, N+11, N+29/30/40)
SYSID = INSTANCE + 1
GCS_PORT = 14550 + INSTANCE
GCS2_PORT = 14551 + INSTANCE
TCP_PORT = 5760 + 10 * INSTANCE
RESULT = mavutil.mavlink


def _gcs(*argv: str, key=None, timeout_s: float = 60.0) -> subprocess.CompletedProcess:
    extra = ["--signing-key", str(key)] if key is not None else []
    return subprocess.run([sys.executable, "-m", "gcs_tools", *argv, "--connect",
                           f"udpin:127.0.0.1:{GCS_PORT}", *extra], cwd=REPO,
                          capture_output=True, text=True, timeout=timeout_s)


def _ack(m, command: int, *params: float, timeout_s: float = 3.0):
    p = list(params) + [0.0] * (7 - len(params))
    m.mav.command_long_send(SYSID, 1, command, 0, *p)
    return wait_msg(m, "COMMAND_ACK", timeout_s, lambda a: a.command == command)


def _newest_setpoint(m, settle_s: float = 1.5) -> float:
    last = None
    deadline = time.monotonic() + settle_s
    while time.monotonic() < deadline or last is None:
        msg = wait_msg(m, "NAMED_VALUE_FLOAT", 5.0, lambda n: n.name == "AS_SP")
        assert msg is not None, "no AS_SP telemetry"
        last = float(msg.value)
    return last


def test_signed_commands_work_and_unsigned_ones_are_refused_with_telemetry_flowing(tmp_path):
    passphrase = "hfa-signing-" + secrets.token_hex(12)  # never seen before: no chance hit
    key = hashlib.sha256(passphrase.encode()).digest()
    keyfile = tmp_path / "signing.key"
    keyfile.write_text(passphrase + "\n")
    state, tlog = tmp_path / "state", tmp_path / "sitl.tlog"
    sitl = Process("sitl", ["-m", "autopilot", "sitl", "--instance", str(INSTANCE),
                            "--zenoh-port", str(free_tcp_port()), "--state-dir", str(state),
                            "--tlog", str(tlog), "--signing-key", str(keyfile)], tmp_path)
    outputs: list[str] = []
    unsigned = mp = None
    try:
        wait_for(lambda: "tcp   listening" in sitl.log(), 60, "the emulator's MAVLink links")
        time.sleep(3.0)  # a few seconds of steady flight before learning

        # -- with the key: learning, then a setpoint ------------------------------------
        r = _gcs("learn", "--timeout", "200", key=keyfile, timeout_s=260)
        outputs.append(r.stdout + r.stderr)
        assert r.returncode == 0, r.stdout + r.stderr + sitl.log()[-3000:]
        assert "learned gain K" in r.stdout
        r = _gcs("setpoint", "21.5", key=keyfile)
        outputs.append(r.stdout + r.stderr)
        assert r.returncode == 0 and "ACCEPTED" in r.stdout, r.stdout + r.stderr
        # (a client that reads from now on: one left unread through the learning run would
        # have its TCP backlog dropped by the server)
        unsigned = connect_pymavlink(f"tcp:127.0.0.1:{TCP_PORT}")
        hb = wait_heartbeat_from(unsigned, SYSID, 10.0)
        assert hb is not None and hb.get_msgbuf()[2] & RESULT.MAVLINK_IFLAG_SIGNED
        assert _newest_setpoint(unsigned) == pytest.approx(21.5, abs=1e-4)

        # -- without the key, the same commands are refused -----------------------------
        r = _gcs("learn", "--timeout", "20")
        outputs.append(r.stdout + r.stderr)
        assert r.returncode == 1 and "learning not started: DENIED" in r.stderr, r.stderr
        r = _gcs("setpoint", "21")
        outputs.append(r.stdout + r.stderr)
        assert r.returncode == 1 and "DENIED" in r.stderr, r.stdout + r.stderr
        ack = _ack(unsigned, RESULT.MAV_CMD_DO_CHANGE_SPEED, 0, 22.0, -1)
        assert ack is not None and ack.result == RESULT.MAV_RESULT_DENIED
        ack = _ack(unsigned, RESULT.MAV_CMD_REQUEST_MESSAGE,
                   RESULT.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
        assert ack is not None and ack.result == RESULT.MAV_RESULT_DENIED
        unsigned.mav.param_set_send(SYSID, 1, b"AS_MAX", 29.5, RESULT.MAV_PARAM_TYPE_REAL32)
        unsigned.mav.set_mode_send(SYSID, RESULT.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 0)
        time.sleep(1.0)
        r = _gcs("params", "get", "AS_MAX", key=keyfile)
        outputs.append(r.stdout + r.stderr)
        assert r.returncode == 0 and "29.5" not in r.stdout, r.stdout + r.stderr
        hb = wait_msg(unsigned, "HEARTBEAT", 3.0)
        assert hb is not None and hb.custom_mode != 0  # still GUIDED, not MANUAL
        assert _newest_setpoint(unsigned) == pytest.approx(21.5, abs=1e-4)
        assert wait_msg(unsigned, "VFR_HUD", 3.0) is not None  # telemetry still flows
        r = _gcs("setpoint", "21", "--heartbeat-timeout", "3", key=tmp_path / "missing")
        outputs.append(r.stdout + r.stderr)
        assert r.returncode == 2 and "cannot read signing key" in r.stderr
        wrong = tmp_path / "wrong.key"
        wrong.write_text("not-the-passphrase")
        r = _gcs("setpoint", "21", "--heartbeat-timeout", "3", key=wrong)
        outputs.append(r.stdout + r.stderr)
        assert r.returncode == 1 and "none signed with this key" in r.stderr, r.stderr

        # -- MAVProxy: refused without the key, obeyed after `signing key` ---------------
        mp = MavproxySession(f"udpin:127.0.0.1:{GCS2_PORT}", str(tmp_path))
        assert mp.wait_for("online system", 30) is not None, mp.output()
        mp.send("setspeed 22")
        assert mp.wait_for("DO_CHANGE_SPEED: DENIED", 10) is not None, mp.output()
        mp.send(f"signing key {passphrase}")
        assert mp.wait_for("Setup signing key", 10) is not None, mp.output()
        mp.send("setspeed 22")
        assert mp.wait_for("DO_CHANGE_SPEED: ACCEPTED", 10) is not None, mp.output()
        assert _newest_setpoint(unsigned) == pytest.approx(22.0, abs=1e-4)
        mp.close()
        # ... or signed from the start, with the passphrase in ~/.mavproxy/signing.keys
        home = tmp_path / "mavproxy-home"
        (home / ".mavproxy").mkdir(parents=True)
        (home / ".mavproxy" / "signing.keys").write_text(
            f"127.0.0.1:{GCS2_PORT} {passphrase}\n")
        mp = MavproxySession(f"udpin:127.0.0.1:{GCS2_PORT}", str(home))
        assert mp.wait_for("online system", 30) is not None, mp.output()
        mp.send("setspeed 21")
        assert mp.wait_for("DO_CHANGE_SPEED: ACCEPTED", 10) is not None, mp.output()
        assert _newest_setpoint(unsigned) == pytest.approx(21.0, abs=1e-4)
    finally:
        if mp is not None:
            mp.close()
        if unsigned is not None:
            unsigned.close()
        sitl.proc.send_signal(2)
        try:
            sitl.proc.wait(timeout=15)
        finally:
            sitl.stop()

    # -- the key is in none of our logs, outputs or files ---------------------------------
    secrets_ = [key, key.hex().encode(), key.hex().upper().encode(), passphrase.encode()]
    texts = {"emulator log": sitl.log().encode(), "gcs_tools output": "".join(outputs).encode()}
    texts.update({str(p): p.read_bytes() for p in [tlog, *state.rglob("*")] if p.is_file()})
    assert len(texts) >= 4 and tlog.stat().st_size > 10_000
    leaks = [name for name, data in texts.items() if any(s in data for s in secrets_)]
    assert not leaks, f"the signing key appears in {leaks}"
