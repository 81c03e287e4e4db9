"""Small protocol services: SET_MODE, REQUEST_DATA_STREAM, TIMESYNC, PING, the empty mission
and the MAVFTP refusal. Each takes the handler context, where the request came from, and the
message."""

from __future__ import annotations

from autopilot.mavlink.codec import mavlink
from autopilot.mavlink.commands import set_mode_number
from autopilot.mavlink.context import Handler, HandlerContext, Request

# MAVLink FTP (mavlink.io/en/services/ftp.html): NAK opcode and "unknown command" error. MAVProxy
# tries MAVFTP for the parameter download first; an immediate NAK avoids its ~11 s fallback.
FTP_OPCODE_NAK = 129
FTP_ERR_UNKNOWN_COMMAND = 7
FTP_PAYLOAD_LEN = 251


def set_mode(ctx: HandlerContext, req: Request, msg) -> None:
    """SET_MODE (QGC's way for PX4/generic); ArduPilot acks it with the message id: so do we."""
    reply = set_mode_number(ctx, msg.base_mode, msg.custom_mode)
    ctx.ack(req, mavlink.MAVLINK_MSG_ID_SET_MODE, reply.result)
    if reply.text:
        ctx.statustext(mavlink.MAV_SEVERITY_WARNING, reply.text)


def request_data_stream(ctx: HandlerContext, req: Request, msg) -> None:
    ctx.schedule(req.link).request_data_stream(
        msg.req_stream_id, float(msg.req_message_rate), bool(msg.start_stop), req.now_s)


def timesync(ctx: HandlerContext, req: Request, msg) -> None:
    if msg.tc1 == 0:  # a request: answer with our time in ns (MAVLink timesync protocol)
        ctx.reply(req, mavlink.MAVLink_timesync_message(int(req.now_s * 1e9), msg.ts1))


def ping(ctx: HandlerContext, req: Request, msg) -> None:
    if msg.target_system == 0 and msg.target_component == 0:  # a request, not a reply
        ctx.reply(req, mavlink.MAVLink_ping_message(
            msg.time_usec, msg.seq, req.src_system, req.src_component))


def mission_request_list(ctx: HandlerContext, req: Request, msg) -> None:
    """No missions, fences or rally points: count 0 (QGC waits 15-30 s without an answer)."""
    ctx.reply(req, mavlink.MAVLink_mission_count_message(
        req.src_system, req.src_component, 0, msg.mission_type))


def ftp_nak(ctx: HandlerContext, req: Request, msg) -> None:
    """NAK every MAVFTP request at once (payload layout: seq u16, session, opcode, size,
    req_opcode, burst_complete, padding, offset u32, data[239])."""
    p = bytes(msg.payload)
    seq = int.from_bytes(p[0:2], "little")
    payload = bytearray(FTP_PAYLOAD_LEN)
    payload[0:2] = ((seq + 1) % 65536).to_bytes(2, "little")
    payload[2] = p[2]  # session
    payload[3] = FTP_OPCODE_NAK
    payload[4] = 1  # data size: one error byte
    payload[5] = p[3]  # req_opcode: the opcode being refused
    payload[12] = FTP_ERR_UNKNOWN_COMMAND
    ctx.reply(req, mavlink.MAVLink_file_transfer_protocol_message(
        0, req.src_system, req.src_component, list(payload)))


HANDLERS: dict[str, Handler] = {
    "SET_MODE": set_mode,
    "REQUEST_DATA_STREAM": request_data_stream,
    "TIMESYNC": timesync,
    "PING": ping,
    "MISSION_REQUEST_LIST": mission_request_list,
    "FILE_TRANSFER_PROTOCOL": ftp_nak,
}
