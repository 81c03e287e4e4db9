"""10,000 random and mutated MAVLink frames on each link (gcs, api, gcs2 over UDP, and TCP):
the endpoint keeps heartbeating throughout and answers on every link afterwards.

Run twice: against the endpoint on its fake vehicle (the demo) and against the whole
emulator (``python -m autopilot sitl``: the real autopilot on a real-time plant), where the
random valid frames also reach the real command, mode and parameter handlers."""

import socket
import threading
import time

import pytest
from pymavlink import mavutil

from . import fuzz_frames
from .conftest import connect_pymavlink, run_demo, run_sitl, wait_heartbeat_from, wait_msg

pytestmark = [pytest.mark.integration, pytest.mark.timeout(240)]
INSTANCE = 54
SITL_INSTANCE = 106  # shares no port with the other test instances
N_FRAMES = 10_000
BURST = 100


def _heartbeat_watch(m, stop, times):
    while not stop.is_set():
        hb = m.recv_match(type="HEARTBEAT", blocking=True, timeout=0.3)
        if hb is not None and hb.get_srcSystem() == m.expected_sysid:
            times.append(time.monotonic())


@pytest.mark.parametrize("target", ["demo", "emulator"])
def test_fuzzed_links_keep_heartbeating_and_answering(tmp_path, target):
    runner = (run_demo(INSTANCE, tmp_path) if target == "demo"
              else run_sitl(SITL_INSTANCE, tmp_path))
    with runner as demo:
        host = "127.0.0.1"
        clients = {name: connect_pymavlink(f"udpin:{host}:{demo.udp(name).peer_port}")
                   for name in ("gcs", "api", "gcs2")}
        clients["tcp"] = connect_pymavlink(f"tcp:{host}:{demo.tcp_port}")
        for m in clients.values():
            assert wait_heartbeat_from(m, demo.sysid)
        # gcs2 binds an ephemeral port: learn it from where its heartbeats come from (pymavlink
        # keeps the senders of a udpin link in .clients)
        gcs2_port = next(iter(clients["gcs2"].clients))[1]
        targets = {"gcs": demo.udp("gcs").bind_port, "api": demo.udp("api").bind_port,
                   "gcs2": gcs2_port}
        stop = threading.Event()
        hb_times: list[float] = []
        watcher = threading.Thread(target=_heartbeat_watch,
                                   args=(clients["gcs"], stop, hb_times), daemon=True)
        watcher.start()
        t_start = time.monotonic()
        try:
            udp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            tcp = socket.create_connection((host, demo.tcp_port), timeout=5)
            for k, port in enumerate(targets.values()):
                for i, f in enumerate(fuzz_frames.frames(100 + k, N_FRAMES, demo.sysid)):
                    udp.sendto(f, (host, port))
                    if i % BURST == BURST - 1:
                        time.sleep(0.002)  # paced so the frames are processed, not dropped
            for i, f in enumerate(fuzz_frames.frames(200, N_FRAMES, demo.sysid)):
                tcp.sendall(f)
                if i % BURST == BURST - 1:
                    time.sleep(0.002)
            t_end = time.monotonic()
            time.sleep(1.5)
            assert demo.proc.poll() is None, f"the {target} process died"
            in_window = [t for t in hb_times if t_start <= t <= t_end + 1.5]
            assert len(in_window) >= int(t_end - t_start), (len(in_window), t_end - t_start)
            gaps = [b - a for a, b in zip(in_window, in_window[1:], strict=False)]
            assert not gaps or max(gaps) < 2.0
        finally:
            stop.set()
            watcher.join(2)
            udp.close()
            tcp.close()
        for name, m in clients.items():
            # A client that did not read during the flood has a full socket buffer (UDP drops
            # what does not fit): drain it first, and retry like real clients do.
            drain_until = time.monotonic() + 5.0
            while time.monotonic() < drain_until and m.recv_match(blocking=False) is not None:
                pass
            ack = None
            for _attempt in range(3):
                m.mav.command_long_send(demo.sysid, 1, mavutil.mavlink.MAV_CMD_REQUEST_MESSAGE,
                                        0, mavutil.mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION,
                                        0, 0, 0, 0, 0, 0)
                ack = wait_msg(m, "COMMAND_ACK", 1.0, lambda a: a.command == 512)
                if ack is not None:
                    break
            assert ack is not None and ack.result == 0, name
            assert wait_msg(m, "HEARTBEAT", 2.0) is not None, name
            m.close()
