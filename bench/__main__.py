"""Run every benchmark module ``bench/bench_*.py`` and print one table.

Each module exposes ``run() -> list[BenchRow]``. ``python -m bench NAME ...``
runs only the named modules (e.g. ``plant``).
"""

from __future__ import annotations

import os

# As the service entry points do: one BLAS thread (threaded OpenBLAS made the small
# learning solves 4-30x slower on this machine), set before anything imports numpy.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import dataclasses
import importlib
import json
import pkgutil
import subprocess
import sys

from bench.common import BenchRow, format_table


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    import bench

    names = sorted(
        m.name[len("bench_"):] for m in pkgutil.iter_modules(bench.__path__)
        if m.name.startswith("bench_")
    )
    unknown = [a for a in argv if a not in names and a != "--one"]
    if unknown:
        print(f"bench: unknown benchmark(s) {unknown}; available: {names}", file=sys.stderr)
        return 2
    if len(argv) == 2 and argv[0] == "--one":  # a child: one module, rows as JSON lines
        mod = importlib.import_module(f"bench.bench_{argv[1]}")
        for row in mod.run():
            print(ROW_TAG + json.dumps(dataclasses.asdict(row)), flush=True)
        return 0
    rows: list[BenchRow] = []
    for name in argv or names:
        rows.extend(_run_isolated(name))
        print(f"[{name} done]", file=sys.stderr, flush=True)
    print(format_table(rows))
    return 0


ROW_TAG = "BENCHROW "


def _run_isolated(name: str) -> list[BenchRow]:
    """Run one benchmark module in a fresh interpreter: what one leaves behind (zenoh's
    runtime threads after the bus benchmark cost the lockstep benchmark about 8 %, measured)
    cannot skew the next."""
    out = subprocess.run([sys.executable, "-m", "bench", "--one", name], check=True,
                         stdout=subprocess.PIPE, text=True).stdout
    return [BenchRow(**json.loads(line[len(ROW_TAG):])) for line in out.splitlines()
            if line.startswith(ROW_TAG)]


if __name__ == "__main__":
    raise SystemExit(main())
