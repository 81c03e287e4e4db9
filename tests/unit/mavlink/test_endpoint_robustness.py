"""Garbage in: the endpoint never raises, keeps heartbeating and keeps answering."""

from autopilot.mavlink import signing
from autopilot.mavlink.codec import mavlink
from autopilot.mavlink.endpoint import EndpointConfig
from autopilot.mavlink.tlog import TlogWriter, record
from tests.integration.mavlink import fuzz_frames

from .conftest import GCS_PEER, Gcs, World, acks, of_type


def test_random_and_mutated_frames_do_not_break_the_endpoint():
    w = World()
    for k, data in enumerate(fuzz_frames.frames(1234, 5000, target_system=1)):
        w.ep.receive("gcs", GCS_PEER, data, 1.0 + k * 1e-4)
        if k % 500 == 0:
            w.ep.tick(1.0 + k * 1e-4)
    assert w.ep.counters["rx_errors"] > 1000 and w.ep.counters["rx_msgs"] > 1000
    assert w.ep.counters["handler_errors"] == 0  # absurd values are refused, not crashed on
    w.run(1.5, 2.0)  # ticking on in time (the heartbeat due meanwhile goes out late here)
    msgs = w.gcs.decode(w.run(2.0, 4.0))
    assert len(of_type(msgs, "HEARTBEAT")) == 2
    fresh = Gcs(w.ep, "gcs", GCS_PEER, sysid=200)
    assert acks(fresh.command(mavlink.MAV_CMD_DO_CHANGE_SPEED, 0, 21.0, 0, now_s=5.0))


def test_unsigned_commands_are_denied_while_signed_telemetry_flows():
    key = bytes(range(32))
    w = World(EndpointConfig(signing_key=key))
    msgs = w.gcs.command(mavlink.MAV_CMD_DO_CHANGE_SPEED, 0, 22.0, 0)
    assert acks(msgs)[0].result == mavlink.MAV_RESULT_DENIED
    assert w.vehicle.snapshot().airspeed_setpoint_m_s != 22.0
    _, pmsgs = w.gcs.send(mavlink.MAVLink_param_set_message(1, 1, b"AS_MAX", 28.0, 9), 1.0)
    assert w.params.get("AS_MAX") == 22.5 and not of_type(pmsgs, "PARAM_VALUE")
    # telemetry still flows, signed: a client with the key verifies it
    rx = Gcs(w.ep, "gcs", GCS_PEER)
    signing.enable(rx.rx, key, 0, 1.7e9, sign_outgoing=False)
    rx.rx.signing.allow_unsigned_callback = None
    hbs = of_type(rx.decode(w.run(2.0, 3.1)), "HEARTBEAT")
    assert hbs and all(h.get_signed() for h in hbs)


def test_signed_telemetry_is_accepted_by_a_client_that_starts_later():
    key = bytes(range(32))
    clock = [1.7e9]
    w = World(EndpointConfig(signing_key=key))
    w.ep._unix_time = lambda: clock[0]
    w.run(0.0, 2.0)
    clock[0] += 300.0  # a client with the key joins five minutes later
    late = Gcs(w.ep, "gcs", GCS_PEER)
    signing.enable(late.rx, key, 0, clock[0], sign_outgoing=False)
    late.rx.signing.allow_unsigned_callback = None
    hbs = of_type(late.decode(w.run(2.0, 3.1)), "HEARTBEAT")
    assert hbs and all(h.get_signed() for h in hbs)


def test_signed_commands_are_accepted():
    key = bytes(range(32))
    w = World(EndpointConfig(signing_key=key))
    signed = Gcs(w.ep, "gcs", GCS_PEER)
    signing.enable(signed.tx, key, 3, 1.7e9, sign_outgoing=True)
    msgs = signed.command(mavlink.MAV_CMD_DO_CHANGE_SPEED, 0, 22.0, 0)
    assert acks(msgs)[0].result == mavlink.MAV_RESULT_ACCEPTED
    assert w.vehicle.snapshot().airspeed_setpoint_m_s == 22.0


def test_key_file_forms(tmp_path):
    (tmp_path / "hex").write_text(bytes(range(32)).hex() + "\n")
    (tmp_path / "raw").write_bytes(bytes(range(100, 132)))
    (tmp_path / "pass").write_text("secret phrase\n")
    assert signing.load_key(tmp_path / "hex") == bytes(range(32))
    assert signing.load_key(tmp_path / "raw") == bytes(range(100, 132))
    import hashlib
    assert signing.load_key(tmp_path / "pass") == hashlib.sha256(b"secret phrase").digest()


def test_traffic_sink_sees_both_directions_and_tlog_is_readable(tmp_path):
    from pymavlink import mavutil

    path = tmp_path / "t.tlog"
    writer = TlogWriter(path, clock=lambda: 1.7e9)
    w = World()
    w.ep._traffic_sink = writer.write
    w.gcs.command(mavlink.MAV_CMD_DO_CHANGE_SPEED, 0, 22.0, 0)
    w.run(0.0, 1.0)
    writer.close()
    log = mavutil.mavlink_connection(str(path))
    types = set()
    for _ in range(1000):
        m = log.recv_match()
        if m is None:
            break
        types.add(m.get_type())
    assert {"COMMAND_LONG", "COMMAND_ACK", "HEARTBEAT"} <= types
    assert record(b"\xfd", 1.0)[:8] == (1_000_000).to_bytes(8, "big")


def test_statustext_flood_is_rate_limited():
    w = World()
    out = []
    for k in range(200):  # 200 denied commands in one second
        o, _ = w.gcs.send(mavlink.MAVLink_command_long_message(
            1, 1, mavlink.MAV_CMD_DO_CHANGE_SPEED, 0, 0, 99.0 + k, 0, 0, 0, 0, 0), k * 0.005)
        out.extend(o)
    texts = of_type(w.api.decode(out), "STATUSTEXT")
    assert 30 <= len(texts) <= 41  # burst 30 + 10/s over 1 s
    assert w.ep.counters["texts_dropped"] == 200 - len(texts)
    assert len(acks(w.gcs.decode(out))) == 200  # every command is still acked
