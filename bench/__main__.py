"""Run every benchmark module ``bench/bench_*.py`` and print one table.

Each module exposes ``run() -> list[BenchRow]``. ``python -m bench NAME ...``
runs only the named modules (e.g. ``plant``).
"""

from __future__ import annotations

import os

# As the service entry points do: one BLAS thread (threaded OpenBLAS made the small
# learning solves 4-30x slower on this machine), set before anything imports numpy.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import importlib
import pkgutil
import sys

from bench.common import BenchRow, format_table


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    import bench

    names = sorted(
        m.name[len("bench_"):] for m in pkgutil.iter_modules(bench.__path__)
        if m.name.startswith("bench_")
    )
    unknown = [a for a in argv if a not in names]
    if unknown:
        print(f"bench: unknown benchmark(s) {unknown}; available: {names}", file=sys.stderr)
        return 2
    rows: list[BenchRow] = []
    for name in argv or names:
        mod = importlib.import_module(f"bench.bench_{name}")
        rows.extend(mod.run())
        print(f"[{name} done]", file=sys.stderr, flush=True)
    print(format_table(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
