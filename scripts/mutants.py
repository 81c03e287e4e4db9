#!/usr/bin/env python3
"""Show that tests can fail: run them on the real code and on a deliberately broken learner.

For each named mutation the working tree (``git ls-files``: tracked and untracked, not
ignored) is copied to a temporary directory, one small text patch is applied there at a
known anchor (the script stops if the anchor is not found exactly once), and the given
pytest node ids are run in the copy with this interpreter (``PYTHONPATH`` set to the copy,
and checked: the venv's editable install would otherwise import /work/main). The real run
uses an unpatched copy made the same way. Prints a table: test, real, then one column per
mutation (``pass`` / ``FAIL``); exit status 0 when every test passes on the real code and
fails on at least one of the mutants asked for.

    .venv/bin/python scripts/mutants.py -m a1-start-gain \\
        tests/unit/autopilot/test_steadiness_and_gains.py::test_the_papers_protocol_from_k0_meets_the_learning_bars

Mutations (``--list``):

- ``a1-start-gain``: Algorithm 1's policy iteration (``solve_policy_iteration``, z of
  dimension up to 9: Algorithm 1's 8) returns the gain it started from, accepted, as if
  learned;
- ``a2-start-gain``: the same for Algorithm 2 (z of dimension above 9: its 19 ``z_bar``);
- ``oe-start-model``: the output-error fit returns the model it started from (the
  packaged 5 deg model), accepted, and the gain is designed on it;
- ``psd-unchecked``: the semidefiniteness check of ``P`` (``checks.psd_problem``: the data
  show K0 is not stabilizing, or the final ``P``) never finds a problem;
- ``plant-no-warm-up``: the plant service's run() skips ``warm_up_compiled``;
- ``heartbeat-stops-on-vehicle-error``: the MAVLink endpoint sends no heartbeat once the
  vehicle's snapshot has raised (its other streams go on).
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree

ROOT = Path(__file__).resolve().parent.parent


@dataclass(frozen=True)
class Mutation:
    path: str
    anchor: str
    replacement: str
    what: str


_A1_RETURN = ("    return LearningResult(accepted=True, reason=None, reason_code=\"\", K=K, "
              "P=Ps[-1],\n")
MUTATIONS = {
    "a1-start-gain": Mutation(
        "autopilot/learning/algorithm1.py", _A1_RETURN,
        "    if n_z <= 9:  # MUTANT a1-start-gain: the start gain, as if learned\n"
        "        K = np.asarray(K0, float)\n" + _A1_RETURN,
        "Algorithm 1's solve returns its start gain, accepted"),
    "a2-start-gain": Mutation(
        "autopilot/learning/algorithm1.py", _A1_RETURN,
        "    if n_z > 9:  # MUTANT a2-start-gain: the start gain, as if learned\n"
        "        K = np.asarray(K0, float)\n" + _A1_RETURN,
        "Algorithm 2's solve (same policy iteration, z_bar of 19) returns its start gain"),
    "psd-unchecked": Mutation(
        "autopilot/learning/checks.py",
        "        np.linalg.cholesky(P + shift * np.eye(P.shape[0]))\n        return None\n",
        "        return None  # MUTANT psd-unchecked: no P is ever indefinite\n",
        "the policy iteration's P_0 and final-P semidefiniteness checks pass whatever P is"),
    "plant-no-warm-up": Mutation(
        "plant_sim/service.py", "            warm_up_compiled(self.config)\n",
        "            pass  # MUTANT plant-no-warm-up\n",
        "the real-time plant service starts its loop without compiling its numba paths"),
    "heartbeat-stops-on-vehicle-error": Mutation(
        "autopilot/mavlink/endpoint.py", "            if lk.schedule.heartbeat_due(now_s):\n",
        "            if lk.schedule.heartbeat_due(now_s) and not self.counters[\"vehicle_errors\"]:"
        "  # MUTANT\n",
        "the endpoint stops heartbeating once the vehicle's snapshot has failed (streams go on)"),
    "oe-start-model": Mutation(
        "autopilot/learning/antithetic.py",
        "    n_read = int(taken.sum())\n",
        "    fit = __import__('dataclasses').replace(  # MUTANT oe-start-model: the start model\n"
        "        fit, A=np.array(data.A0, float), B=np.array(data.B0, float))\n"
        "    n_read = int(taken.sum())\n",
        "the output-error fit returns its start model"),
}


def copy_tree(dest: Path, base: str | None = None, overlay: tuple[str, ...] = ()) -> None:
    """The working tree's files (tracked and untracked, not ignored) copied under ``dest``;
    with ``base``, the files of that commit instead, then the ``overlay`` paths from the
    working tree (a test file being written against a tree others are changing)."""
    if base is not None:
        dest.mkdir(parents=True)
        archive = subprocess.run(["git", "archive", base], cwd=ROOT, capture_output=True,
                                 check=True).stdout
        subprocess.run(["tar", "-x", "-C", str(dest)], input=archive, check=True)
        for rel in overlay:
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / rel, dest / rel)
        return
    out = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
                         cwd=ROOT, capture_output=True, check=True).stdout
    for rel in sorted(set(out.decode().split("\0")) - {""}):
        src = ROOT / rel
        if not src.is_file() or rel.startswith(("wheelhouse/", ".venv/")):
            continue  # deleted in the working tree, or not code
        target = dest / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(src, target)


def apply(dest: Path, name: str) -> None:
    m = MUTATIONS[name]
    path = dest / m.path
    text = path.read_text()
    count = text.count(m.anchor)
    if count != 1:
        raise SystemExit(f"mutation {name}: anchor found {count} times in {m.path} "
                         f"(expected once):\n{m.anchor}")
    path.write_text(text.replace(m.anchor, m.replacement, 1))


_PYTEST_IN_COPY = """
import sys
# the venv's editable install would import a module missing from the copy from /work/main
sys.meta_path[:] = [f for f in sys.meta_path if "__editable__" not in getattr(f, "__module__", "")
                    and "__editable__" not in getattr(type(f), "__module__", "")]
import pytest
sys.exit(pytest.main(sys.argv[1:]))
"""


def run_tests(tree: Path, node_ids: list[str], timeout_s: float) -> dict[str, str]:
    """The node ids run in ``tree`` (one pytest run): each test's 'pass' or 'FAIL' by its
    node id (a file or a parametrized test gives one row per test it collects; a test that
    errors, or a run that times out, is a failure)."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    probe = subprocess.run([sys.executable, "-c", "import autopilot; print(autopilot.__file__)"],
                           cwd=tree, env=env, capture_output=True, text=True, check=True)
    if not Path(probe.stdout.strip()).resolve().is_relative_to(tree.resolve()):
        raise SystemExit(f"the copy's code is not what gets imported: {probe.stdout.strip()}")
    xml = tree / "mutants-junit.xml"
    try:
        p = subprocess.run([sys.executable, "-c", _PYTEST_IN_COPY, "-q", "-p", "no:cacheprovider",
                            f"--junitxml={xml}", *node_ids], cwd=tree, env=env,
                           capture_output=True, text=True, timeout=timeout_s)
        print("\n".join(f"  {tree.name}: {line}" for line in p.stdout.strip().splitlines()[-1:]),
              flush=True)
    except subprocess.TimeoutExpired:
        print(f"  {tree.name}: timeout after {timeout_s:.0f} s", flush=True)
    results = {}
    if xml.exists():
        for case in ElementTree.parse(xml).getroot().iter("testcase"):
            module = case.get("classname", "")
            path = module.replace(".", "/") + ".py"
            node = f"{path}::{case.get('name')}"
            bad = any(c.tag in ("failure", "error") for c in case)
            skipped = any(c.tag == "skipped" for c in case)
            results[node] = "skip" if skipped else ("FAIL" if bad else "pass")
    for node in node_ids:  # a node that did not even collect (an import error) fails
        if not any(k == node or k.startswith(node + "::") or k.startswith(node + "[")
                   for k in results):
            results = {k: v for k, v in results.items() if not k.startswith(".py::")}
            results[node] = "ERROR"
    return results


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("-m", "--mutation", action="append", choices=sorted(MUTATIONS),
                    help="a mutation to run the tests against (repeatable)")
    ap.add_argument("--list", action="store_true", help="list the mutations and exit")
    ap.add_argument("--no-real", action="store_true", help="skip the run on the real code")
    ap.add_argument("--timeout", type=float, default=900.0, help="per test, s")
    ap.add_argument("--base", help="copy this commit (git archive) instead of the working tree")
    ap.add_argument("--with", dest="overlay", action="append", default=[],
                    help="with --base: a path copied from the working tree over it (repeatable)")
    ap.add_argument("--keep", action="store_true", help="keep the copies (printed)")
    ap.add_argument("nodes", nargs="*", help="pytest node ids, relative to the repository")
    args = ap.parse_args(argv)
    if args.list:
        for name, m in MUTATIONS.items():
            print(f"{name:16s} {m.path}: {m.what}")
        return 0
    if not args.nodes or not args.mutation:
        ap.error("give at least one --mutation and one test node id")
    base = Path(tempfile.mkdtemp(prefix="hfa-mutants-"))
    columns: dict[str, dict[str, str]] = {}
    try:
        for name in ([] if args.no_real else ["real"]) + args.mutation:
            tree = base / name
            copy_tree(tree, args.base, tuple(args.overlay))
            if name != "real":
                apply(tree, name)
            print(f"{name}: {tree}", flush=True)
            columns[name] = run_tests(tree, args.nodes, args.timeout)
    finally:
        if args.keep:
            print(f"copies kept in {base}")
        else:
            shutil.rmtree(base, ignore_errors=True)
    names = list(columns)
    tests = list(dict.fromkeys(t for n in names for t in columns[n]))
    if not tests:
        print("no test ran")
        return 1
    width = max(len(t) for t in tests)
    print()
    print(f"{'test':{width}s}  " + "  ".join(f"{n:>14s}" for n in names))
    for t in tests:
        print(f"{t:{width}s}  " + "  ".join(f"{columns[n].get(t, 'absent'):>14s}"
                                            for n in names))
    mutants = [n for n in names if n != "real"]
    good = all(("real" not in columns or columns["real"].get(t) == "pass")
               and any(columns[n].get(t) == "FAIL" for n in mutants) for t in tests)
    return 0 if good else 1


if __name__ == "__main__":
    sys.exit(main())
