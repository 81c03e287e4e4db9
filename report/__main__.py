"""``make report`` (``python -m report [N_REPEATS]``): the paper's reproduction into ``reports/``.

``N_REPEATS`` (default 50, the paper's Fig. 17) is the number of repeated learning runs; the
rest is :func:`report.build.run` with its defaults.
"""

import sys
import time

from report.build import N_REPEATS, run

if __name__ == "__main__":
    t0 = time.monotonic()
    path = run(n_repeats=int(sys.argv[1]) if len(sys.argv) > 1 else N_REPEATS)
    print(f"report written to {path} in {time.monotonic() - t0:.0f} s")
    sys.exit(0)
