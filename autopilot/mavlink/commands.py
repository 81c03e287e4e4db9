"""COMMAND_LONG / COMMAND_INT handling: one handler per command, acks to the requester.

Every command gets exactly one COMMAND_ACK addressed to the requester's system/component, sent
in the same call that received the command (well within the 0.5 s clients wait). Unknown
commands get MAV_RESULT_UNSUPPORTED. A repeat of the same command with the same parameters from
the same requester within :data:`DEDUP_WINDOW_S` (MAVSDK retransmits) is answered with the
stored reply and not executed again.

The long-running learn (MAV_CMD_USER_1) answers IN_PROGRESS with progress 0..100 at least every
:data:`PROGRESS_PERIOD_S`, IN_PROGRESS again to duplicates from the same requester, and exactly
one final ack: ACCEPTED when the gain was applied, FAILED when it was rejected or stopped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from autopilot.mavlink import streams, telemetry
from autopilot.mavlink.codec import mavlink
from autopilot.mavlink.context import Handler, HandlerContext, Request
from autopilot.mavlink.personality import autopilot_version
from autopilot.mavlink.vehicle import Outcome, Result
from autopilot.parameters import LearningStatus

DEDUP_WINDOW_S = 1.5
PROGRESS_PERIOD_S = 0.5
LEARN_TIMEOUT_S = 2400.0
"""A learn command's final ack comes by then at the latest (FAILED): the longest run the
parameters allow, output error's 2 x 600 s windows and 300 s gap with its fit, in real time."""
CMD_LEARN = mavlink.MAV_CMD_USER_1
SPEED_NO_CHANGE = -1.0
SPEED_CRUISE = -2.0

_RESULT = {Result.ACCEPTED: mavlink.MAV_RESULT_ACCEPTED,
           Result.DENIED: mavlink.MAV_RESULT_DENIED,
           Result.TEMPORARILY_REJECTED: mavlink.MAV_RESULT_TEMPORARILY_REJECTED}


@dataclass(frozen=True)
class Command:
    """A COMMAND_LONG or COMMAND_INT normalized to seven float parameters."""

    command: int
    params: tuple[float, ...]
    src_system: int
    src_component: int

    @classmethod
    def from_msg(cls, msg) -> Command:
        if msg.get_type() == "COMMAND_INT":
            p = (msg.param1, msg.param2, msg.param3, msg.param4, float(msg.x), float(msg.y),
                 msg.z)
        else:
            p = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6,
                 msg.param7)
        return cls(msg.command, tuple(float(v) for v in p), msg.get_srcSystem(),
                   msg.get_srcComponent())

    def p(self, k: int) -> float:
        return self.params[k - 1]


@dataclass
class Reply:
    result: int
    text: str = ""
    after: list = field(default_factory=list)  # messages sent right after the ack
    progress: int = 0


def _from_outcome(o: Outcome, what: str) -> Reply:
    if o.accepted:
        return Reply(mavlink.MAV_RESULT_ACCEPTED)
    return Reply(_RESULT.get(o.result, mavlink.MAV_RESULT_FAILED),
                 f"{what}: {o.reason}" if o.reason else f"{what} refused")


def _same(a: tuple[float, ...], b: tuple[float, ...]) -> bool:
    return all(x == y or (math.isnan(x) and math.isnan(y)) for x, y in zip(a, b, strict=True))


# --- handlers ------------------------------------------------------------------------------
def _change_speed(ctx: HandlerContext, cmd: Command) -> Reply:
    speed_type, speed = cmd.p(1), cmd.p(2)
    if speed_type not in (mavlink.SPEED_TYPE_AIRSPEED, mavlink.SPEED_TYPE_GROUNDSPEED):
        return Reply(mavlink.MAV_RESULT_DENIED, f"Speed type {speed_type:g} not supported")
    if speed == SPEED_NO_CHANGE:
        return Reply(mavlink.MAV_RESULT_ACCEPTED)
    if speed == SPEED_CRUISE:
        speed = float(ctx.params.get("AS_CRUISE"))
    lo, hi = float(ctx.params.get("AS_MIN")), float(ctx.params.get("AS_MAX"))
    if not math.isfinite(speed) or not lo <= speed <= hi:
        return Reply(mavlink.MAV_RESULT_DENIED, f"Speed {speed:g} outside {lo:g}..{hi:g} m/s")
    return _from_outcome(ctx.vehicle.set_airspeed_setpoint(speed), "Speed")


def _autotune(ctx: HandlerContext, cmd: Command) -> Reply:
    if cmd.p(1) == 1:
        return _from_outcome(ctx.vehicle.start_learning(), "Learning")
    if cmd.p(1) == 0:
        return _from_outcome(ctx.vehicle.stop_learning(), "Stop learning")
    return Reply(mavlink.MAV_RESULT_DENIED, "AUTOTUNE_ENABLE p1 must be 0 or 1")


def set_mode_number(ctx: HandlerContext, base_mode: float, custom_mode: float) -> Reply:
    if not (int(base_mode) & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED):
        return Reply(mavlink.MAV_RESULT_DENIED, "Only custom modes are supported")
    mode = ctx.personality.mode_from_number(int(custom_mode)) if math.isfinite(custom_mode) \
        else None
    if mode is None:
        return Reply(mavlink.MAV_RESULT_DENIED, f"Mode {custom_mode:g} not available")
    return _from_outcome(ctx.vehicle.set_mode(mode), "Mode")


def _do_set_mode(ctx: HandlerContext, cmd: Command) -> Reply:
    return set_mode_number(ctx, cmd.p(1), cmd.p(2))


def producible(ctx: HandlerContext, msg_id: int) -> list | None:
    """The message(s) REQUEST_MESSAGE can answer for ``msg_id``, else None."""
    if msg_id == mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
        return [autopilot_version(ctx.personality, ctx.system_id)]
    if msg_id == mavlink.MAVLINK_MSG_ID_HEARTBEAT:
        return [telemetry.heartbeat(ctx.personality, ctx.snapshot())]
    s = streams.STREAMS_BY_ID.get(msg_id)
    if s is None:
        return None
    built = s.build(ctx.telemetry_context())
    return built if isinstance(built, list) else [built]


def _request_message(ctx: HandlerContext, cmd: Command) -> Reply:
    msg_id = cmd.p(1)
    msgs = producible(ctx, int(msg_id)) if math.isfinite(msg_id) and msg_id >= 0 else None
    if msgs is None:
        return Reply(mavlink.MAV_RESULT_UNSUPPORTED)
    return Reply(mavlink.MAV_RESULT_ACCEPTED, after=msgs)


def _autopilot_capabilities(ctx: HandlerContext, cmd: Command) -> Reply:
    return Reply(mavlink.MAV_RESULT_ACCEPTED,
                 after=producible(ctx, mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION))


def _home_position(ctx: HandlerContext, cmd: Command) -> Reply:
    return Reply(mavlink.MAV_RESULT_ACCEPTED,
                 after=producible(ctx, mavlink.MAVLINK_MSG_ID_HOME_POSITION))


def _set_message_interval(ctx: HandlerContext, cmd: Command, req: Request) -> Reply:
    msg_id, interval_us = cmd.p(1), cmd.p(2)
    if not (math.isfinite(msg_id) and math.isfinite(interval_us)):
        return Reply(mavlink.MAV_RESULT_DENIED, "Interval not finite")
    if int(msg_id) == mavlink.MAVLINK_MSG_ID_HEARTBEAT:
        ok = interval_us in (0, 1e6)
        return Reply(mavlink.MAV_RESULT_ACCEPTED if ok else mavlink.MAV_RESULT_DENIED,
                     "" if ok else "Heartbeat stays at 1 Hz")
    if not ctx.schedule(req.link).set_interval(int(msg_id), interval_us, req.now_s):
        return Reply(mavlink.MAV_RESULT_UNSUPPORTED)
    return Reply(mavlink.MAV_RESULT_ACCEPTED)


def _get_message_interval(ctx: HandlerContext, cmd: Command, req: Request) -> Reply:
    msg_id = int(cmd.p(1)) if math.isfinite(cmd.p(1)) else -1
    if msg_id == mavlink.MAVLINK_MSG_ID_HEARTBEAT:
        interval_us = 1_000_000
    elif msg_id in streams.STREAMS_BY_ID:
        iv = ctx.schedule(req.link).interval_s(msg_id)
        interval_us = -1 if iv is None else int(iv * 1e6)
    else:
        return Reply(mavlink.MAV_RESULT_UNSUPPORTED)
    return Reply(mavlink.MAV_RESULT_ACCEPTED,
                 after=[mavlink.MAVLink_message_interval_message(msg_id, interval_us)])


_SIMPLE = {
    mavlink.MAV_CMD_DO_CHANGE_SPEED: _change_speed,
    mavlink.MAV_CMD_GUIDED_CHANGE_SPEED: _change_speed,
    mavlink.MAV_CMD_DO_AUTOTUNE_ENABLE: _autotune,
    mavlink.MAV_CMD_DO_SET_MODE: _do_set_mode,
    mavlink.MAV_CMD_REQUEST_MESSAGE: _request_message,
    mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: _autopilot_capabilities,
    mavlink.MAV_CMD_GET_HOME_POSITION: _home_position,
}
_PER_LINK = {
    mavlink.MAV_CMD_SET_MESSAGE_INTERVAL: _set_message_interval,
    mavlink.MAV_CMD_GET_MESSAGE_INTERVAL: _get_message_interval,
}


# --- long-running learn -------------------------------------------------------------------
@dataclass
class LearnJob:
    req: Request
    cmd: Command
    target_episode: int
    started_s: float
    last_ack_s: float


class CommandProcessor:
    """Executes commands for one endpoint; keeps the dedup cache and the learn job."""

    def __init__(self) -> None:
        self._recent: dict[tuple, tuple[tuple[float, ...], Reply, float]] = {}
        self.job: LearnJob | None = None

    def handle(self, ctx: HandlerContext, req: Request, msg: mavlink.MAVLink_message) -> None:
        """Execute a COMMAND_LONG or COMMAND_INT and acknowledge it to the requester."""
        cmd = Command.from_msg(msg)
        if cmd.command == CMD_LEARN:
            self._learn(ctx, req, cmd)
            return
        key = (req.link, req.peer, cmd.src_system, cmd.src_component, cmd.command)
        prev = self._recent.get(key)
        if prev is not None and req.now_s - prev[2] <= DEDUP_WINDOW_S and _same(prev[0],
                                                                                 cmd.params):
            self._send(ctx, req, cmd, prev[1], announce=False)
            return
        if cmd.command in _SIMPLE:
            reply = _SIMPLE[cmd.command](ctx, cmd)
        elif cmd.command in _PER_LINK:
            reply = _PER_LINK[cmd.command](ctx, cmd, req)
        else:
            reply = Reply(mavlink.MAV_RESULT_UNSUPPORTED)
        self._recent[key] = (cmd.params, reply, req.now_s)
        self._send(ctx, req, cmd, reply, announce=True)

    def _send(self, ctx: HandlerContext, req: Request, cmd: Command, reply: Reply,
              announce: bool) -> None:
        ctx.ack(req, cmd.command, reply.result, reply.progress)
        for m in reply.after:
            ctx.reply(req, m)
        if announce and reply.text:
            ctx.statustext(mavlink.MAV_SEVERITY_WARNING
                          if reply.result != mavlink.MAV_RESULT_ACCEPTED
                          else mavlink.MAV_SEVERITY_INFO, reply.text)

    def _learn(self, ctx: HandlerContext, req: Request, cmd: Command) -> None:
        job = self.job
        if job is not None:
            same = (job.cmd.src_system, job.cmd.src_component) == (cmd.src_system,
                                                                   cmd.src_component)
            if same:
                ctx.ack(req, cmd.command, mavlink.MAV_RESULT_IN_PROGRESS, self._progress(ctx))
            else:
                ctx.ack(req, cmd.command, mavlink.MAV_RESULT_TEMPORARILY_REJECTED)
            return
        before = ctx.snapshot()
        outcome = ctx.vehicle.start_learning()
        if not outcome.accepted:
            self._send(ctx, req, cmd, _from_outcome(outcome, "Learning"), announce=True)
            return
        after = ctx.snapshot(refresh=True)
        target = before.learning_episode if before.learning_phase.active \
            else before.learning_episode + 1
        if after.learning_phase.active:
            target = after.learning_episode
        self.job = LearnJob(req, cmd, target, req.now_s, req.now_s)
        ctx.ack(req, cmd.command, mavlink.MAV_RESULT_IN_PROGRESS, self._progress(ctx))

    def _progress(self, ctx: HandlerContext) -> int:
        p = ctx.snapshot().learning_progress
        return int(min(99.0, max(0.0, 100.0 * p))) if math.isfinite(p) else 0

    def tick(self, ctx: HandlerContext, now_s: float) -> None:
        """Drive the learn job: periodic IN_PROGRESS, one final ack; expire the dedup cache."""
        self._recent = {k: v for k, v in self._recent.items()
                        if now_s - v[2] <= DEDUP_WINDOW_S}
        job = self.job
        if job is None:
            return
        snap = ctx.snapshot()
        done = snap.learning_episode >= job.target_episode and not snap.learning_phase.active
        if done or now_s - job.started_s > LEARN_TIMEOUT_S:
            self.job = None
            ok = done and snap.learning_phase is LearningStatus.APPLIED
            ctx.ack(job.req, job.cmd.command,
                   mavlink.MAV_RESULT_ACCEPTED if ok else mavlink.MAV_RESULT_FAILED,
                   100 if ok else 0)
            return
        if now_s - job.last_ack_s >= PROGRESS_PERIOD_S:
            job.last_ack_s = now_s
            ctx.ack(job.req, job.cmd.command, mavlink.MAV_RESULT_IN_PROGRESS, self._progress(ctx))


def _on_command(ctx: HandlerContext, req: Request, msg: mavlink.MAVLink_message) -> None:
    ctx.commands.handle(ctx, req, msg)


HANDLERS: dict[str, Handler] = {"COMMAND_LONG": _on_command, "COMMAND_INT": _on_command}
"""COMMAND_LONG and COMMAND_INT, both executed by the endpoint's :class:`CommandProcessor`."""
