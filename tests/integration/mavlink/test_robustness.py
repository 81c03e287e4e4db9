"""Random and mutated MAVLink frames on each link (gcs, api, gcs2 over UDP, and TCP): the
endpoint keeps heartbeating throughout (no gap over 1.5 s) and answers every later valid
command on every link.

Run twice: 10,000 frames a link against the endpoint on its fake vehicle (the demo), and
100,000 a link against the whole emulator (``python -m autopilot sitl``: the real autopilot
on a real-time plant; issue 12 item 4), where the random valid frames also reach the real
command, mode and parameter handlers. The frames go out in batches, each confirmed handled
by the endpoint before the next (``fuzz_flood``): none is lost in a socket buffer, and no
time is spent sleeping.
"""

import select
import socket
import threading
import time

import pytest
from pymavlink import mavutil

from . import fuzz_flood, fuzz_frames
from .conftest import connect_pymavlink, run_demo, run_sitl, wait_heartbeat_from, wait_msg

pytestmark = [pytest.mark.integration, pytest.mark.timeout(300)]
INSTANCE = 54
SITL_INSTANCE = 106  # shares no port with the other test instances
N_FRAMES = {"demo": 10_000, "emulator": 100_000}
MAX_HEARTBEAT_GAP_S = 1.5
HOST = "127.0.0.1"


def _heartbeat_watch(sock: socket.socket, sysid: int, stop: threading.Event,
                     times: list[float], senders: dict[int, int]) -> None:
    """Arrival times of ``sysid``'s HEARTBEATs on a raw socket (one frame per datagram; no
    parsing, so the watcher keeps up with the whole telemetry stream)."""
    while not stop.is_set():
        r, _, _ = select.select([sock], [], [], 0.2)
        if not r:
            continue
        data, addr = sock.recvfrom(65535)
        if data[:1] == b"\xfd" and data[7:10] == b"\0\0\0" and data[5] == sysid:
            times.append(time.monotonic())
            senders[addr[1]] = senders.get(addr[1], 0) + 1


def _raw_listener(port: int) -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
    s.bind((HOST, port))
    return s


def _gcs2_port(sock: socket.socket, sysid: int, timeout_s: float = 5.0) -> int:
    """gcs2 binds an ephemeral port: learn it from where its heartbeats come from."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        r, _, _ = select.select([sock], [], [], 0.2)
        if r:
            data, addr = sock.recvfrom(65535)
            if data[:1] == b"\xfd" and data[7:10] == b"\0\0\0" and data[5] == sysid:
                return addr[1]
    raise AssertionError("no heartbeat on the gcs2 port")


@pytest.mark.parametrize("target", ["demo", "emulator"])
def test_fuzzed_links_keep_heartbeating_and_answering(tmp_path, target):
    n = N_FRAMES[target]
    runner = (run_demo(INSTANCE, tmp_path) if target == "demo"
              else run_sitl(SITL_INSTANCE, tmp_path))
    with runner as demo:
        sysid = demo.sysid
        gcs2_listener = _raw_listener(demo.udp("gcs2").peer_port)
        try:
            gcs2_port = _gcs2_port(gcs2_listener, sysid)
        finally:
            gcs2_listener.close()
        watch_sock = _raw_listener(demo.udp("gcs").peer_port)
        stop = threading.Event()
        hb_times: list[float] = []
        watcher = threading.Thread(target=_heartbeat_watch,
                                   args=(watch_sock, sysid, stop, hb_times, {}), daemon=True)
        watcher.start()
        results = {}
        try:
            deadline = time.monotonic() + 10
            while not hb_times and time.monotonic() < deadline:
                time.sleep(0.05)
            assert hb_times, "no heartbeat before the flood"
            t_start = time.monotonic()
            targets = {"gcs": demo.udp("gcs").bind_port, "api": demo.udp("api").bind_port,
                       "gcs2": gcs2_port}
            for k, (name, port) in enumerate(targets.items()):
                frames = list(fuzz_frames.frames(100 + k, n, sysid))
                with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as udp:
                    udp.bind((HOST, 0))
                    results[name] = fuzz_flood.flood_udp(udp, (HOST, port), frames, tag=k)
            frames = list(fuzz_frames.frames(200, n, sysid))
            with socket.create_connection((HOST, demo.tcp_port), timeout=5) as tcp:
                results["tcp"] = fuzz_flood.flood_tcp(tcp, frames, tag=9)
            t_end = time.monotonic()
            time.sleep(MAX_HEARTBEAT_GAP_S)
        finally:
            stop.set()
            watcher.join(2)
            watch_sock.close()
        for name, r in results.items():
            print(f"{target} {name}: {r.frames} frames in {r.seconds:.1f} s "
                  f"({r.frames / r.seconds:.0f}/s), {r.batches} batches, {r.resyncs} resyncs")
        assert demo.proc.poll() is None, f"the {target} process died"
        assert all(r.frames == n for r in results.values()), results
        window = [t for t in hb_times if t_start - MAX_HEARTBEAT_GAP_S <= t]
        gaps = [b - a for a, b in zip(window, window[1:], strict=False)]
        print(f"{target}: flood {t_end - t_start:.1f} s, {len(window)} heartbeats, "
              f"worst gap {max(gaps):.2f} s")
        assert window[0] <= t_start and window[-1] >= t_end
        assert max(gaps) <= MAX_HEARTBEAT_GAP_S, max(gaps)
        if target == "emulator":  # its log (the demo's .tlog is binary)
            log = demo.tlog.read_text()
            print(f"emulator: {log.count('holding trim')} plant watchdog trips in the flood")
            assert "Traceback" not in log, log[-3000:]

        clients = {name: connect_pymavlink(f"udpin:{HOST}:{demo.udp(name).peer_port}")
                   for name in ("gcs", "api", "gcs2")}
        clients["tcp"] = connect_pymavlink(f"tcp:{HOST}:{demo.tcp_port}")
        try:
            for name, m in clients.items():
                assert wait_heartbeat_from(m, sysid), name
                ack = None
                for _attempt in range(3):  # as real clients do (UDP may drop)
                    m.mav.command_long_send(sysid, 1, mavutil.mavlink.MAV_CMD_REQUEST_MESSAGE,
                                            0, mavutil.mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION,
                                            0, 0, 0, 0, 0, 0)
                    ack = wait_msg(m, "COMMAND_ACK", 1.0, lambda a: a.command == 512)
                    if ack is not None:
                        break
                assert ack is not None and ack.result == 0, name
                m.mav.param_request_read_send(sysid, 1, b"AS_MIN", -1)
                assert wait_msg(m, "PARAM_VALUE", 2.0,
                                lambda p: p.param_id == "AS_MIN") is not None, name
        finally:
            for m in clients.values():
                m.close()
