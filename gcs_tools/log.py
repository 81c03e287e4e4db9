"""``hfa-gcs log --out FILE.tlog --seconds S``: record the vehicle's MAVLink traffic as a tlog.

Every message received from the vehicle (starting with the heartbeat that opened the link) is
written as the raw frame it arrived in, stamped with its arrival time, in the format MAVProxy and
pymavlink read (:mod:`gcs_tools.tlog`). Prints a count per message type at the end.
"""

from __future__ import annotations

import collections
import sys
import time
from pathlib import Path

from gcs_tools import cli, tlog

PROG = "hfa-gcs log"


def format_summary(path: str, seconds: float, counts: dict[str, int]) -> list[str]:
    """``wrote 412 messages in 10.0 s to x.tlog`` and ``  VFR_HUD 40 (4.0/s)`` per type."""
    total = sum(counts.values())
    lines = [f"wrote {total} messages in {seconds:.1f} s to {path}"]
    for name, n in sorted(counts.items(), key=lambda kv: (-kv[1], kv[0])):
        rate = n / seconds if seconds > 0 else 0.0
        lines.append(f"  {name:<22s} {n:6d} ({rate:.1f}/s)")
    return lines


def build_parser():
    p = cli.parser(PROG, __doc__.splitlines()[0])
    p.add_argument("--out", required=True, metavar="FILE.tlog", help="tlog to write")
    p.add_argument("--seconds", type=cli.positive_float, required=True, metavar="S",
                   help="how long to record")
    cli.add_link_arguments(p)
    return p


def _stamp(msg) -> float:
    t = getattr(msg, "_timestamp", None)  # arrival time set by the receiver
    return float(t) if t else time.time()


def run(link, args, out=None) -> int:
    out = out or sys.stdout
    counts: collections.Counter[str] = collections.Counter()
    t0 = link.clock()
    with open(args.out, "wb") as f:
        msg = link.heartbeat
        while True:
            if msg is not None:
                f.write(tlog.record(bytes(msg.get_msgbuf()), _stamp(msg)))
                counts[msg.get_type()] += 1
            left = args.seconds - (link.clock() - t0)
            if left <= 0:
                break
            msg = link.recv(min(left, 0.5))
    for line in format_summary(args.out, link.clock() - t0, counts):
        print(line, file=out)
    return cli.EXIT_OK


def main(argv: list[str] | None = None, connect=None) -> int:
    try:
        args = cli.parse(build_parser(), argv)
        parent = Path(args.out).resolve().parent
        if not parent.is_dir():
            raise ValueError(f"directory {parent} does not exist")
    except (cli.UsageError, ValueError) as exc:
        return cli.usage_error(PROG, exc)
    try:
        return cli.with_link(PROG, args, lambda link: run(link, args), connect)
    except OSError as exc:
        return cli.fail(PROG, f"cannot write {args.out}: {exc}")


if __name__ == "__main__":
    sys.exit(main())
