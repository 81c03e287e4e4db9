"""Command line: ``python -m hfa_bus {router,doc,c-header,check}``.

- ``router [--listen EP ...] [--connect EP ...]``: a zenoh router until SIGINT/SIGTERM.
- ``doc [--write] [--output PATH]``: the bus contract document (stdout, or the file).
- ``c-header [--output PATH]``: ``hfa_bus.h`` (stdout, or the file).
- ``check --vehicle NAME [--seconds S]``: conformance of a live device (exit 1 if not).

Bad arguments print one line and exit 2; a router that cannot open exits 1.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hfa_bus.zenoh_bus import DEFAULT_ENDPOINT, BusOpenError


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m hfa_bus", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("router", help="run a zenoh router (no zenohd needed)")
    r.add_argument("--listen", action="append", metavar="ENDPOINT",
                   help=f"endpoint to listen on (repeatable; default {DEFAULT_ENDPOINT})")
    r.add_argument("--connect", action="append", default=[], metavar="ENDPOINT",
                   help="another router to mesh with (repeatable)")
    d = sub.add_parser("doc", help="print or write docs/bus-contract.md")
    d.add_argument("--write", action="store_true",
                   help="write docs/bus-contract.md of this checkout")
    d.add_argument("--output", type=Path, help="write to this path instead")
    c = sub.add_parser("c-header", help="print or write hfa_bus.h")
    c.add_argument("--output", type=Path, help="write to this path")
    from hfa_bus.check_cli import add_check_arguments

    add_check_arguments(sub.add_parser("check", help="check a live device against the contract"))
    return p


def _emit(text: str, output: Path | None) -> None:
    if output is None:
        sys.stdout.write(text)
        return
    output.parent.mkdir(parents=True, exist_ok=True)
    output.write_text(text)
    print(f"wrote {output}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse already printed the one-line reason
        return int(exc.code or 0)
    if args.command == "doc":
        from hfa_bus.doc import DOC_PATH, contract_markdown

        # --write targets the checkout the package runs from (editable install / repo root)
        repo = Path(__file__).resolve().parents[1]
        out = args.output or (repo / DOC_PATH if args.write else None)
        _emit(contract_markdown(), out)
        return 0
    if args.command == "check":
        from hfa_bus.check_cli import run_check

        return run_check(args)
    if args.command == "c-header":
        from hfa_bus.c_header import c_header

        _emit(c_header(), args.output)
        return 0
    from hfa_bus.router import router_config, serve_until_signal

    try:
        config = router_config(args.listen or [DEFAULT_ENDPOINT], args.connect)
    except ValueError as exc:
        print(f"hfa_bus router: {exc}", file=sys.stderr)
        return 2
    try:
        serve_until_signal(config, lambda line: print(line, flush=True), keep_handlers=True)
    except BusOpenError as exc:
        print(f"hfa_bus router: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    from hfa_bus.stopping import exit_process

    exit_process(main())  # without Python's module teardown: a bounded stop (see there)
