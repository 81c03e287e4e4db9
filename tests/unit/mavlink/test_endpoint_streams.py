"""Heartbeat, identity and telemetry streams of the pure endpoint, in injected time."""

import math
from collections import Counter

import numpy as np
import pytest

from autopilot.mavlink import telemetry
from autopilot.mavlink.codec import mavlink
from autopilot.mavlink.endpoint import EndpointConfig, MavlinkEndpoint
from autopilot.mavlink.telemetry import EARTH_RADIUS_M, Origin, PositionIntegrator
from autopilot.mavlink.vehicle import FakeVehicle, Mode, VehicleSnapshot
from autopilot.parameters import ParameterStore

from .conftest import Gcs, of_type


def test_heartbeat_is_1_hz_with_the_arduplane_identity(world):
    msgs = world.gcs.decode(world.run(0.0, 10.0))
    hbs = of_type(msgs, "HEARTBEAT")
    assert len(hbs) == 10
    hb = hbs[0]
    assert hb.type == mavlink.MAV_TYPE_FIXED_WING
    assert hb.autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
    assert hb.base_mode & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert hb.custom_mode == 15  # GUIDED
    assert hb.get_srcSystem() == 1 and hb.get_srcComponent() == 1


def test_heartbeat_continues_when_the_vehicle_is_paused(world):
    msgs = world.gcs.decode(world.run(0.0, 5.0, step_vehicle=False))
    assert len(of_type(msgs, "HEARTBEAT")) == 5


def test_default_stream_rates_over_20_s(world):
    counts = Counter(m.get_type() for m in world.gcs.decode(world.run(0.0, 20.0)))
    # NAMED_VALUE_FLOAT carries 5 names per send at 2 Hz
    expected = {"SYS_STATUS": 20, "VFR_HUD": 80, "ATTITUDE": 200, "GLOBAL_POSITION_INT": 80,
                "GPS_RAW_INT": 20, "SYSTEM_TIME": 20, "EXTENDED_SYS_STATE": 20,
                "NAMED_VALUE_FLOAT": 200}
    for name, n in expected.items():
        assert counts[name] == pytest.approx(n, abs=1), name
    assert counts["HOME_POSITION"] == 0  # only on request


def test_set_message_interval_survives_request_data_stream(world):
    att = mavlink.MAVLINK_MSG_ID_ATTITUDE
    world.gcs.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, att, 50_000, now_s=0.0)  # 20 Hz
    world.gcs.send(mavlink.MAVLink_request_data_stream_message(
        1, 1, mavlink.MAV_DATA_STREAM_ALL, 2, 1), 0.0)
    counts = Counter(m.get_type() for m in world.gcs.decode(world.run(0.0, 10.0)))
    assert counts["ATTITUDE"] == pytest.approx(200, abs=1)
    assert counts["VFR_HUD"] == pytest.approx(20, abs=1)  # legacy 2 Hz applies to the rest


def test_stream_settings_are_per_link(world):
    world.gcs.send(mavlink.MAVLink_request_data_stream_message(
        1, 1, mavlink.MAV_DATA_STREAM_ALL, 0, 0), 0.0)
    out = world.run(0.0, 5.0)
    gcs = Counter(m.get_type() for m in world.gcs.decode(out))
    api = Counter(m.get_type() for m in world.api.decode(out))
    assert gcs["ATTITUDE"] == 0 and gcs["HEARTBEAT"] == 5
    assert api["ATTITUDE"] == pytest.approx(50, abs=1)


def test_interval_zero_restores_the_parameter_default(world):
    att = mavlink.MAVLINK_MSG_ID_ATTITUDE
    world.gcs.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, att, -1, now_s=0.0)
    assert world.ep.schedule("gcs").interval_s(att) is None
    world.gcs.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, att, 0, now_s=2.0)
    assert world.ep.schedule("gcs").interval_s(att) == pytest.approx(0.1)


def test_rate_parameter_change_reaches_every_link(world):
    assert world.params.set("TEL_HUD_HZ", 10.0).ok
    world.ep.tick(0.0)
    hud = mavlink.MAVLINK_MSG_ID_VFR_HUD
    assert world.ep.schedule("gcs").interval_s(hud) == pytest.approx(0.1)
    assert world.ep.schedule("api").interval_s(hud) == pytest.approx(0.1)


def test_vfr_hud_and_attitude_carry_the_snapshot_in_si(world):
    world.vehicle.set_airspeed_setpoint(25.0)
    msgs = world.gcs.decode(world.run(0.0, 3.0))
    hud = of_type(msgs, "VFR_HUD")[-1]
    s = world.vehicle.snapshot()
    assert hud.airspeed == pytest.approx(s.airspeed_m_s, abs=0.2)
    assert hud.alt == pytest.approx(12192.0)
    att = of_type(msgs, "ATTITUDE")[-1]
    assert att.pitch == pytest.approx(s.pitch_rad, abs=0.01)


def test_sys_status_sets_geofence_and_prearm_health(world):
    st = of_type(world.gcs.decode(world.run(0.0, 1.5)), "SYS_STATUS")[-1]
    for bit in (mavlink.MAV_SYS_STATUS_GEOFENCE, mavlink.MAV_SYS_STATUS_PREARM_CHECK):
        assert st.onboard_control_sensors_present & bit
        assert st.onboard_control_sensors_health & bit
    world.vehicle.set_plant_connected(False)
    msgs = world.gcs.decode(world.run(2.0, 3.5))
    st = of_type(msgs, "SYS_STATUS")[-1]
    assert not st.onboard_control_sensors_health & mavlink.MAV_SYS_STATUS_PREARM_CHECK
    assert st.onboard_control_sensors_health & mavlink.MAV_SYS_STATUS_GEOFENCE
    assert any("Plant link lost" in m.text for m in of_type(msgs, "STATUSTEXT"))


def test_position_integrates_airspeed_along_heading():
    origin = Origin(10.0, 20.0, 100.0)
    pos = PositionIntegrator(origin)
    for k in range(101):  # 100 s at 20 m/s heading east
        pos.update(VehicleSnapshot(time_boot_ms=k * 1000, airspeed_m_s=20.0,
                                   heading_rad=math.pi / 2))
    lat, lon = pos.lat_lon_deg()
    assert pos.east_m == pytest.approx(2000.0, abs=1e-9)
    assert lat == pytest.approx(10.0, abs=1e-12)
    expect = 20.0 + math.degrees(2000.0 / (EARTH_RADIUS_M * math.cos(math.radians(10.0))))
    assert lon == pytest.approx(expect, abs=1e-12)


def test_global_position_uses_origin_and_altitude(world):
    gp = of_type(world.gcs.decode(world.run(0.0, 2.0)), "GLOBAL_POSITION_INT")[-1]
    o = Origin()
    assert gp.alt == 12192000 and gp.relative_alt == int((12192.0 - o.ground_alt_m) * 1000)
    assert gp.lat > int(o.lat_deg * 1e7)  # flying north from the origin
    assert gp.lon == int(round(o.lon_deg * 1e7))


def test_named_values_have_short_names_and_carry_the_setpoint(world):
    world.vehicle.set_airspeed_setpoint(22.0)
    nv = {m.name: m.value for m in of_type(world.gcs.decode(world.run(0.0, 1.0)),
                                           "NAMED_VALUE_FLOAT")}
    assert all(len(n) <= 10 for n in nv)
    assert nv["AS_SP"] == pytest.approx(22.0)


def test_mode_change_shows_in_heartbeat_and_statustext(world):
    world.ep.tick(0.0)
    world.vehicle.set_mode(Mode.MANUAL)
    msgs = world.gcs.decode(world.run(0.01, 1.5))
    assert of_type(msgs, "HEARTBEAT")[-1].custom_mode == 0
    assert any(m.text == "Mode MANUAL" for m in of_type(msgs, "STATUSTEXT"))


def test_statustext_is_ascii_and_one_message_up_to_50_bytes():
    (msg,) = telemetry.statustexts(mavlink.MAV_SEVERITY_INFO, "é" * 50, 9)
    assert msg.text == "?" * 50 and msg.id == 0 and msg.chunk_seq == 0


@pytest.mark.parametrize(("n", "chunks"), [(51, 2), (100, 3), (249, 5), (250, 6), (900, 6)])
def test_a_longer_statustext_goes_in_chunks_that_join_into_it(n, chunks):
    text = "".join(chr(ord("a") + i % 26) for i in range(n))
    msgs = telemetry.statustexts(mavlink.MAV_SEVERITY_WARNING, text, 65535)
    assert len(msgs) == chunks
    assert [m.chunk_seq for m in msgs] == list(range(chunks))
    assert {m.id for m in msgs} == {65535}
    assert all(len(m.text) == 50 for m in msgs[:-1]) and len(msgs[-1].text) < 50
    assert "".join(m.text for m in msgs) == text[:250]
    with pytest.raises(ValueError):
        telemetry.statustexts(mavlink.MAV_SEVERITY_WARNING, text, 0)


def test_announced_text_goes_to_every_link_whole_in_chunks(world):
    world.ep.announce("x" * 80, mavlink.MAV_SEVERITY_WARNING)
    world.ep.announce("y" * 60, mavlink.MAV_SEVERITY_WARNING)
    out = world.ep.tick(0.0)
    for client in (world.gcs, world.api):
        sts = of_type(client.decode(out), "STATUSTEXT")
        assert [(st.text, st.id, st.chunk_seq) for st in sts] == [
            ("x" * 50, 1, 0), ("x" * 30, 1, 1), ("y" * 50, 2, 0), ("y" * 10, 2, 1)]
        assert {st.severity for st in sts} == {mavlink.MAV_SEVERITY_WARNING}


def test_a_flood_of_long_texts_is_held_to_the_budget_and_never_sent_in_part(world):
    for i in range(40):
        world.ep.announce(f"{i:02d}" + "z" * 118, mavlink.MAV_SEVERITY_WARNING)  # 3 chunks
    sts = of_type(world.gcs.decode(world.ep.tick(0.0)), "STATUSTEXT")
    assert len(sts) == 30 and world.ep.counters["texts_dropped"] == 30  # 10 of 40 sent
    assert [st.chunk_seq for st in sts] == [0, 1, 2] * 10


def test_snapshot_failure_keeps_heartbeating():
    class Broken(FakeVehicle):
        def snapshot(self):
            raise RuntimeError("core crashed")

    p = ParameterStore()
    ep = MavlinkEndpoint(Broken(p), p, EndpointConfig(system_id=3))
    peer = ("127.0.0.1", 14550)
    ep.open_link("gcs", 0.0, peer)
    gcs = Gcs(ep, "gcs", peer)
    msgs = gcs.decode([o for t in range(6) for o in ep.tick(float(t))])
    # 1 Hz on the whole-second grid after the link opened at 0 (t = 1 .. 5), as a healthy
    # vehicle's; the other streams' frames (sent too) are not heartbeats
    hbs = of_type(msgs, "HEARTBEAT")
    assert len(hbs) == 5, [m.get_type() for m in msgs]
    assert {(hb.get_srcSystem(), hb.get_srcComponent()) for hb in hbs} == {(3, 1)}
    assert ep.counters["vehicle_errors"] >= 5


def _serve(schedules, t0, t1):
    """The server's loop over these schedules, waking at ``next_due_s`` (injected time):
    the wake-up times, and each schedule's send times per stream and of its heartbeats."""
    wakes, sent = [], [{} for _ in schedules]
    now = t0
    while now < t1:
        wakes.append(now)
        for sched, out in zip(schedules, sent, strict=True):
            if sched.heartbeat_due(now):
                out.setdefault("HEARTBEAT", []).append(now)
            for s in sched.due(now):
                out.setdefault(s.name, []).append(now)
        now = max(now, min(sched.next_due_s() for sched in schedules))
    return wakes, sent


def test_links_opened_apart_share_their_wake_ups_and_keep_exact_rates():
    from autopilot.mavlink.streams import StreamSchedule

    values = ParameterStore().values()
    # Opened 0.37 s apart at odd times: without a shared grid every stream of each link had
    # its own phase (36 wake-ups a second for two links); on the grid, 12.
    links = [StreamSchedule(values.__getitem__, 100.013), StreamSchedule(values.__getitem__,
                                                                         100.383)]
    wakes, sent = _serve(links, 100.013, 130.0)
    settled = [t for t in wakes if t >= 101.0]
    assert len(settled) / 29.0 <= 12.5
    for out in sent:
        hb = out["HEARTBEAT"]
        assert np.allclose(np.diff(hb[1:]), 1.0) and hb[1] == pytest.approx(round(hb[1]))
        att = [t for t in out["ATTITUDE"] if t >= 101.0]
        assert np.allclose(np.diff(att), 0.1)  # 10 Hz exactly, on the tenths
        assert len([t for t in out["VFR_HUD"] if 101.0 <= t < 121.0]) == 80  # 4 Hz
    # the same instants on both links once the second has joined the grid
    assert sent[0]["ATTITUDE"][-50:] == sent[1]["ATTITUDE"][-50:]


def test_with_every_stream_off_the_next_deadline_is_the_heartbeat():
    from autopilot.mavlink.streams import StreamSchedule

    sched = StreamSchedule(ParameterStore().values().__getitem__, 10.25, phase_s=0.3)
    sched.request_data_stream(mavlink.MAV_DATA_STREAM_ALL, 0, False, 10.25)
    assert sched.due(10.25) == [] and not sched.heartbeat_due(10.25)
    assert sched.next_due_s() == pytest.approx(10.3)  # the heartbeat's grid point
    assert sched.heartbeat_due(10.3) and sched.next_due_s() == pytest.approx(11.3)


def test_vehicles_of_a_fleet_wake_at_their_own_instants():
    from autopilot.fleet import vehicles
    from autopilot.mavlink.streams import grid_phase, on_grid

    phases = sorted(grid_phase(v.system_id) % 0.1 for v in vehicles(10, 0))
    spacing = np.diff([*phases, phases[0] + 0.1])
    assert spacing.min() >= 0.003  # on the 10 Hz grid, ten vehicles at least 3 ms apart
    p = grid_phase(7)
    t = on_grid(1234.5678, 0.1, p)
    assert t >= 1234.5678 and on_grid(t, 0.25, p) - t < 0.25
    assert ((t - p) / 0.1) == pytest.approx(round((t - p) / 0.1))


def test_the_services_events_reach_the_links_whole_not_cut_at_50_bytes():
    # the learning's reasons ("learning rejected: excitation stopped: dihedral moved 0.51
    # deg", 62 bytes) were cut to 50 by the forwarder before the chunking ever saw them
    from autopilot.app import _statustext_forwarder

    said = []

    class Endpoint:
        def announce(self, text, severity):
            said.append((text, severity))

    class Server:
        endpoint = Endpoint()

    text = "learning rejected: excitation stopped: dihedral moved 0.51 deg"
    _statustext_forwarder(Server())(text)
    assert said == [(text, mavlink.MAV_SEVERITY_WARNING)]
