"""Commands and their COMMAND_ACKs: send, resend while unanswered, match the ack, find a reason.

MAVLink's command protocol: the sender retransmits COMMAND_LONG (``confirmation`` counting up)
until a COMMAND_ACK for that command arrives; the ack is addressed to the sender's system and
component (or 0). Autopilots explain a refusal in a STATUSTEXT (ArduPilot and the HFA autopilot
send it right after the ack), so after a refusal we listen briefly for one.
"""

from __future__ import annotations

from dataclasses import dataclass

from gcs_tools.protocol import mavlink, result_name, text_of

RESEND_PERIOD_S = 1.0
REASON_WAIT_S = 0.5
REASON_SEVERITY = mavlink.MAV_SEVERITY_WARNING  # this or more severe explains a refusal


@dataclass(frozen=True)
class AckResult:
    """Outcome of one command: the ack's result (None: no ack) and the vehicle's reason."""

    command: int
    result: int | None
    progress: int = 0
    reason: str = ""
    waited_s: float = 0.0

    @property
    def accepted(self) -> bool:
        return self.result == mavlink.MAV_RESULT_ACCEPTED

    @property
    def in_progress(self) -> bool:
        return self.result == mavlink.MAV_RESULT_IN_PROGRESS

    def describe(self) -> str:
        """``ACCEPTED``, ``DENIED: <reason>``, or ``no COMMAND_ACK within 3 s``."""
        if self.result is None:
            return f"no COMMAND_ACK within {self.waited_s:g} s"
        name = result_name(self.result)
        return f"{name}: {self.reason}" if self.reason else name


def command_name(command: int) -> str:
    entry = mavlink.enums["MAV_CMD"].get(command)
    return entry.name.removeprefix("MAV_CMD_") if entry is not None else f"command {command}"


def command_long(target_system: int, target_component: int, command: int,
                 params: tuple[float, ...], confirmation: int = 0):
    """A COMMAND_LONG message; ``params`` padded with zeros to seven."""
    p = tuple(float(v) for v in params) + (0.0,) * (7 - len(params))
    if len(p) != 7:
        raise ValueError("a command has at most seven parameters")
    return mavlink.MAVLink_command_long_message(target_system, target_component, command,
                                                confirmation, *p)


def is_ack_for(msg, command: int, source_system: int, source_component: int) -> bool:
    """A COMMAND_ACK for ``command`` addressed to us (or broadcast, 0/0)."""
    return (msg.get_type() == "COMMAND_ACK" and msg.command == command
            and msg.target_system in (0, source_system)
            and msg.target_component in (0, source_component))


def refusal_reason(msg) -> str | None:
    """The text of a STATUSTEXT that could explain a refusal (WARNING or worse), else None."""
    if msg.get_type() != "STATUSTEXT" or msg.severity > REASON_SEVERITY:
        return None
    return text_of(msg.text).strip() or None


def run_command(link, command: int, params: tuple[float, ...],
                timeout_s: float = 3.0, on_message=None) -> AckResult:
    """Send ``command`` until acked or ``timeout_s``; return the first ack's outcome.

    ``on_message(msg)`` sees every message received meanwhile (for live views). An
    IN_PROGRESS ack is returned as is: the caller follows the long-running command.
    """
    t0 = link.clock()
    confirmation = 0
    next_send = t0
    reason = ""
    while True:
        now = link.clock()
        if now - t0 >= timeout_s:
            return AckResult(command, None, reason=reason, waited_s=timeout_s)
        if now >= next_send:
            link.send(command_long(link.target_system, link.target_component, command, params,
                                   confirmation))
            confirmation = min(255, confirmation + 1)
            next_send = now + RESEND_PERIOD_S
        msg = link.recv(min(next_send, t0 + timeout_s) - now)
        if msg is None:
            continue
        if on_message is not None:
            on_message(msg)
        reason = refusal_reason(msg) or reason
        if is_ack_for(msg, command, link.source_system, link.source_component):
            ack = AckResult(command, msg.result, getattr(msg, "progress", 0) or 0, "",
                            link.clock() - t0)
            if ack.accepted or ack.in_progress:
                return ack
            return AckResult(command, ack.result, ack.progress,
                             wait_reason(link, reason, on_message), ack.waited_s)


def wait_reason(link, reason: str, on_message) -> str:
    """The refusal's STATUSTEXT: one already seen, or one arriving within REASON_WAIT_S."""
    deadline = link.clock() + REASON_WAIT_S
    while link.clock() < deadline:
        msg = link.recv(deadline - link.clock())
        if msg is None:
            break
        if on_message is not None:
            on_message(msg)
        text = refusal_reason(msg)
        if text:
            return text
    return reason
