"""Shared command-line plumbing: one-line argument errors (exit 2) and the link options."""

from __future__ import annotations

import argparse
import math
import sys

EXIT_OK = 0
EXIT_FAILED = 1  # the vehicle refused, failed or did not answer
EXIT_USAGE = 2  # bad input: nothing was sent

DEFAULT_CONNECT = "udpin:127.0.0.1:14550"
DEFAULT_HEARTBEAT_TIMEOUT_S = 5.0
DEFAULT_ACK_TIMEOUT_S = 3.0


class UsageError(Exception):
    """Bad command-line input; the message is printed on one line and the exit code is 2."""


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line (``prog: error: ...``) and raise UsageError."""

    def error(self, message: str):  # noqa: D102 - argparse hook
        raise UsageError(message)


def parser(prog: str, description: str) -> OneLineParser:
    return OneLineParser(prog=prog, description=description.replace("``", ""))


def finite_float(text: str) -> float:
    """A finite float, else ValueError with a one-line reason (argparse ``type=`` helper)."""
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return value


def positive_float(text: str) -> float:
    value = finite_float(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be greater than 0")
    return value


def sitl_tcp_url(instance: int) -> str:
    """The TCP link of SITL instance N: port 5760 + 10 N (ArduPilot's ``sim_vehicle.py -I N``
    rule, which HFA SITL follows; its vehicle is system id N + 1)."""
    return f"tcp:127.0.0.1:{5760 + 10 * instance}"


def add_link_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--connect", default=None, metavar="URL",
                   help="MAVLink connection: udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT "
                        f"(default {DEFAULT_CONNECT}, or the --instance's TCP link)")
    p.add_argument("--instance", type=int, default=None, metavar="N",
                   help="a fleet's vehicle: SITL instance N (tcp:127.0.0.1:5760+10N, "
                        "system id N+1; `python -m autopilot fleet` prints each one's N)")
    p.add_argument("--target-system", type=int, default=None, metavar="ID",
                   help="talk only to the vehicle with this system id (a link several "
                        "vehicles share; default: the --instance's, else the first heard)")
    p.add_argument("--heartbeat-timeout", type=positive_float,
                   default=DEFAULT_HEARTBEAT_TIMEOUT_S, metavar="S",
                   help="seconds to wait for the vehicle's heartbeat (default %(default)s)")
    p.add_argument("--source-system", type=int, default=255, metavar="ID",
                   help="our MAVLink system id (default 255, a GCS)")
    p.add_argument("--signing-key", default=None, metavar="FILE",
                   help="MAVLink 2 signing: sign everything sent, believe only signed "
                        "replies. FILE holds 64 hex digits, 32 raw bytes or a passphrase "
                        "(as MAVProxy's `signing key`); the autopilot's --signing-key file")


def parse(p: argparse.ArgumentParser, argv: list[str] | None) -> argparse.Namespace:
    """Parse ``argv``; UsageError on bad input. ``--help`` raises SystemExit(0) as usual."""
    args = p.parse_args(sys.argv[1:] if argv is None else argv)
    if hasattr(args, "source_system") and not 1 <= args.source_system <= 255:
        raise UsageError("--source-system must be 1..255")
    if hasattr(args, "connect"):
        instance = getattr(args, "instance", None)
        if instance is not None and not 0 <= instance <= 253:
            raise UsageError("--instance must be 0..253 (system id 1..254)")
        if getattr(args, "target_system", None) is not None and not (
                1 <= args.target_system <= 255):
            raise UsageError("--target-system must be 1..255")
        if args.connect is None:
            args.connect = DEFAULT_CONNECT if instance is None else sitl_tcp_url(instance)
        if getattr(args, "target_system", None) is None and instance is not None:
            args.target_system = instance + 1
    return args


def usage_error(prog: str, exc: Exception) -> int:
    print(f"{prog}: error: {exc}", file=sys.stderr)
    return EXIT_USAGE


def fail(prog: str, message: str) -> int:
    print(f"{prog}: {message}", file=sys.stderr)
    return EXIT_FAILED


def with_link(prog: str, args: argparse.Namespace, body, connect=None) -> int:
    """Connect as ``args`` say, run ``body(link) -> int``, always close; link errors exit 1.

    ``connect`` defaults to :func:`gcs_tools.link.connect` (tests pass a fake).
    """
    from gcs_tools import link as link_mod
    from gcs_tools import signing

    connect = connect or link_mod.connect
    try:  # a bad key file is bad input: exit 2, nothing sent
        key = signing.load_key(args.signing_key) if args.signing_key else None
    except signing.SigningKeyError as exc:
        return usage_error(prog, exc)
    extra = {}  # only when asked: test fakes of ``connect`` need not know the option
    if getattr(args, "target_system", None) is not None:
        extra["target_system"] = args.target_system
    try:
        lk = connect(args.connect, args.heartbeat_timeout, args.source_system,
                     signing_key=key, **extra)
    except link_mod.LinkError as exc:
        return fail(prog, str(exc))
    try:
        return body(lk)
    except link_mod.LinkError as exc:
        return fail(prog, str(exc))
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130
    finally:
        lk.close()
