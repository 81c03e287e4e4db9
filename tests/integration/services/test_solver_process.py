"""The learning's solver process (``autopilot/solver_process.py``): a solve gives the same
answer as in-process, a save lands on disk, a worker that dies fails its pending jobs with a
reason and the next job starts a new worker, and closing leaves no process behind."""

from __future__ import annotations

import os
import signal
import time

import numpy as np
import pytest

from autopilot.learning.augmented import lqr_pi
from autopilot.learning.confidence import solve_with_confidence
from autopilot.learning.presets import ALGORITHM1, default_weights
from autopilot.methods import SolveJob
from autopilot.solver_process import SolverProcess
from autopilot.state_store import StateStore
from hfa_harness.system import process_alive
from tests.unit.learning.episodes import algorithm1_data
from tests.unit.learning.vfa import system

pytestmark = pytest.mark.integration




def test_solves_saves_restarts_after_a_crash_and_closes(tmp_path):
    s = system()
    Q, R = default_weights()
    K0 = lqr_pi(s, Q, 100 * R)[0]
    data = algorithm1_data(s, K0, ALGORITHM1, 1)
    solver = SolverProcess(tmp_path)
    try:
        solver.start()
        pid = solver.submit("ping").result(30)
        assert pid == solver.pid and pid != os.getpid()
        job = SolveJob(solve_with_confidence, data, Q, R, K0, {"max_disagreement": 0.05})
        result, wall_s = solver.submit("solve", job).result(60)
        here = solve_with_confidence(data, Q, R, K0, max_disagreement=0.05)
        assert result.accepted == here.accepted and wall_s > 0
        np.testing.assert_allclose(result.K, here.K, rtol=1e-12, atol=0)
        solver.submit("save", "record", {"a": np.arange(3.0)}).result(30)
        assert StateStore(tmp_path).load("record").data == {"a": [0.0, 1.0, 2.0]}
        with pytest.raises(RuntimeError, match="unknown job"):
            solver.submit("nonsense").result(30)

        os.kill(pid, signal.SIGKILL)  # the worker dies: the next job gets a new one
        deadline = time.monotonic() + 10
        while process_alive(pid) and time.monotonic() < deadline:
            time.sleep(0.02)
        new_pid = None
        for _ in range(50):
            try:
                new_pid = solver.submit("ping").result(30)
                break
            except RuntimeError:  # sent before the death was seen: failed with a reason
                time.sleep(0.1)
        assert new_pid is not None and new_pid != pid and solver.restarts == 1
    finally:
        last = solver.pid
        solver.close()
    assert last is not None and not process_alive(last)
    with pytest.raises(RuntimeError):
        solver.submit("ping").result(5)
