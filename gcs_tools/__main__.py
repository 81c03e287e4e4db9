"""``hfa-gcs`` / ``python -m gcs_tools``: dispatch ``<command> [args]`` to the command module."""

from __future__ import annotations

import importlib
import os
import sys

from gcs_tools import COMMANDS

USAGE = (f"usage: hfa-gcs [--signing-key FILE] {{{','.join(COMMANDS)}}} ... "
         "(hfa-gcs COMMAND --help for details)")


def _global_options(argv: list[str]) -> tuple[list[str], list[str]]:
    """``--signing-key FILE`` before the command, moved after it (every command that talks
    to a vehicle takes it): ``hfa-gcs --signing-key k learn`` = ``hfa-gcs learn --signing-key
    k``."""
    moved: list[str] = []
    while argv and argv[0].startswith("--signing-key"):
        if argv[0] == "--signing-key":
            if len(argv) < 2:
                raise ValueError("--signing-key needs a FILE")
            moved += argv[:2]
            argv = argv[2:]
        elif argv[0].startswith("--signing-key="):
            moved.append(argv[0])
            argv = argv[1:]
        else:
            break
    return argv, moved


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        argv, moved = _global_options(argv)
    except ValueError as exc:
        print(f"hfa-gcs: error: {exc}", file=sys.stderr)
        return 2
    if not argv or argv[0] in ("-h", "--help"):
        print(USAGE)
        return 0 if argv else 2
    command, rest = argv[0], argv[1:] + moved
    if command not in COMMANDS:
        print(f"hfa-gcs: error: unknown command {command!r}; {USAGE}", file=sys.stderr)
        return 2
    module = importlib.import_module(f"gcs_tools.{command}")
    try:
        return module.main(rest)
    except SystemExit as exc:  # --help
        return exc.code if isinstance(exc.code, int) else 0
    except BrokenPipeError:  # `hfa-gcs watch | head`: the reader left, not an error of ours
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # so the interpreter's final flush is quiet
        return 0


if __name__ == "__main__":
    sys.exit(main())
