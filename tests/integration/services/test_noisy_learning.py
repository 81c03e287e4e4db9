"""Issue 15 safety through the real services: learning on noisy sensors never flies a worse
gain.

Plant and autopilot as two processes over zenoh, lockstep, nonlinear plant at 6 deg (so
that the factory gain, designed at 5 deg, is not the optimum: cost gap 2.2e-3), the
``typical`` sensors at 1/100, learning started over MAVLink with the defaults. Whatever
the data allow, each run ends with a final answer: applied within the issue's bar for
this noise (1e-3), or rejected with a reason (a STATUSTEXT) and the gain in use unchanged
(the first test: rejected, with the reason measured).
The offline ladder (``studies.noise_ladder``) measures the same code without the bus.
"""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest
from pymavlink import mavutil

from autopilot.baseline import factory_gain, load_design_model
from hfa_harness.campaigns import Judge, learn, read_gain
from hfa_harness.system import flying_system
from plant_sim.trim import trim_at
from studies.noise_ladder_services import main as services_main
from studies.noise_ladder_services import one_run as services_one_run

pytestmark = [pytest.mark.integration, pytest.mark.timeout(900)]
INSTANCE = 252  # no port shared with any other test instance (autopilot/mavlink/links.py)
INSTANCE_OE = 143
INSTANCE_HOLD = 161
ETA_DEG = 6.0


def test_learning_on_1_100_of_typical_sensors_applies_within_1e3_or_keeps_the_gain(tmp_path):
    judge = Judge()
    K = factory_gain(load_design_model())
    gap_start = judge.gap(K, ETA_DEG)
    assert 1e-3 < gap_start < 1e-2  # there is something to learn
    with flying_system(tmp_path, tmp_path / "state", INSTANCE,
                       plant_args=("--sync", "lockstep", "--eta-deg", str(ETA_DEG),
                                   "--sensors", "typical", "--sensor-scale", "0.01",
                                   "--seed", "3")) as (svc, obs, gcs):
        # Measured, seed 3, two test runs: all four learning runs start and are rejected by
        # the solve's first check, the noise making the data's P_0 indefinite (min
        # eigenvalues -197, -69.7, -1.1e4, -407: the start instant follows the wall clock,
        # so the data differ run to run): "the data show K0 is not stabilizing", as in 10
        # of 10 seeds of the offline ladder at this noise (docs/learning/noisy-sensors.md).
        # The factory gain stays.
        for _ in range(2):
            ack, text, waited = learn(gcs, obs, max_wait_sim_s=600.0)
            K_after = read_gain(gcs) if gcs.get_param("IRL_K_VALID") else K
            gap = judge.gap(K_after, ETA_DEG)
            print(f"ack {ack.result}: {text!r}, waited {waited:.0f} s,"
                  f" gap {gap_start:.2e} -> {gap:.2e}", flush=True)
            assert ack.result == mavutil.mavlink.MAV_RESULT_FAILED, (ack, text)
            assert text.startswith("learning rejected: the data show K0 is not stabilizing: "
                                   "P_0 is not positive semidefinite"), text
            assert gcs.get_param("IRL_K_VALID") == 0  # nothing learned: the gain in use stays
            np.testing.assert_array_equal(K_after, K)
        assert "departed" not in svc.plant.log()


def test_output_error_on_1_100_of_typical_learns_within_1e3_through_the_services(tmp_path):
    # IRL_METHOD 1 set over MAVLink: +w, quiet, -w (240 s each window), the fit in the
    # solver process; at 6 deg the factory gain is 2.2e-3 off and the fit starts from the
    # packaged 5 deg model. About 9 simulated minutes (under 2 minutes here in lockstep).
    judge = Judge()
    gap_start = judge.gap(factory_gain(load_design_model()), ETA_DEG)
    with flying_system(tmp_path, tmp_path / "state", INSTANCE_OE,
                       plant_args=("--sync", "lockstep", "--eta-deg", str(ETA_DEG),
                                   "--sensors", "typical", "--sensor-scale", "0.01",
                                   "--seed", "4")) as (svc, obs, gcs):
        assert gcs.set_param("IRL_METHOD", 1) == 1
        ack, text, _ = learn(gcs, obs, max_wait_sim_s=600.0, run_timeout_s=1200.0)
        assert ack.result == mavutil.mavlink.MAV_RESULT_ACCEPTED, (text, gcs.texts[-5:])
        gap = judge.gap(read_gain(gcs), ETA_DEG)
        print(f"output error over the bus: gap {gap_start:.2e} -> {gap:.2e}", flush=True)
        assert gap <= 1e-3 and gap < gap_start
        episode = json.loads((svc.state_dir / "last_episode.json").read_text())
        assert episode["applied"] and episode["method"] == 1
        assert episode["data"]["method"] == "output_error"
        assert episode["data"]["n_missing_periods"] == 0
        assert episode["details"]["predicted_gap"] <= 1e-2
        assert any("output error" in t for t in gcs.texts) or "output error" in svc.autopilot.log()
        assert "departed" not in svc.plant.log()


def test_the_hold_filter_set_over_mavlink_takes_over_with_the_sensors_noise(tmp_path):
    # HOLD_EST 1 over MAVLink at 5 deg on the full typical noise: the filter estimates the
    # noise from 10 s of the bus's readings, says so, and takes over; then 150 simulated
    # seconds of hold. What it does to the wander is a statistic of a slow random process
    # (one run through the services moved 0.23-0.44 deg rms, as the seeds do offline:
    # 0.15-0.41), measured seeded offline (tests/unit/autopilot/test_hold_filter_flight.py,
    # studies.hold_wander); here: the data path, the units, and a hold that stays a hold.
    with flying_system(tmp_path, tmp_path / "state", INSTANCE_HOLD,
                       plant_args=("--sync", "lockstep", "--eta-deg", "5",
                                   "--sensors", "typical", "--seed", "2")) as (svc, obs, gcs):
        assert gcs.set_param("HOLD_EST", 1) == 1
        t0 = obs.sim_time()
        for k in range(1, 33):  # read the texts as they come (the socket's buffer is small)
            obs.wait_sim_time(t0 + 5.0 * k, timeout_s=60)
            gcs.poll_texts()
        rows = [r for r in list(obs.rows) if r.time_ns * 1e-9 >= t0]
        said = [t for t in gcs.texts if "hold filter" in t]
        assert len(said) == 1 and said[0].startswith("hold filter in charge: sensor noise"), said
        # the noise it estimated from the bus, in SI: typical is V 0.1 m/s, h 0.5 m,
        # theta 2 mrad, q 2 mrad/s, V' 0.02 m/s^2, h' 0.1 m/s (plant_sim/sensors.py)
        figures = dict(re.findall(r"(V|h|theta|q|V'|h') ([0-9.]+) ", said[0] + " "))
        expected = {"V": 0.1, "h": 0.5, "theta": 2.0, "q": 2.0, "V'": 0.02, "h'": 0.1}
        for name, value in expected.items():
            assert float(figures[name]) == pytest.approx(value, rel=0.2), (name, said[0])
        eta_trim = trim_at(math.radians(5.0)).x[5]
        v_trim_m_s = trim_at(math.radians(5.0)).x[0] * 0.3048
        d = np.degrees([r.eta_rad - eta_trim for r in rows])
        rms, worst = float(np.sqrt(np.mean(d * d))), float(np.abs(d).max())
        dv = max(abs(r.airspeed_m_s - v_trim_m_s) for r in rows)
        print(f"hold filter over the bus: {said[0]}; dihedral from trim {rms:.3f} deg rms, "
              f"{worst:.3f} at most, V within {dv:.3f} m/s, over {len(rows)} samples",
              flush=True)
        assert len(rows) > 15000 and worst < 1.5 and dv < 0.1, (worst, dv)
        assert obs.status.mode.name == "HOLD"
        assert "departed" not in svc.plant.log()


def test_the_services_ladder_measures_a_run_as_the_offline_ladder_does(tmp_path):
    # studies.noise_ladder_services (the ladder through the services): noise-free the run is
    # applied at the Riccati gain with no excursion; at 1/100 of typical it ends with a
    # reason and the (optimal, 5 deg) factory gain stays; the excursions come from the
    # plant's ground truth and are small but not zero.
    ideal = services_one_run(tmp_path, 0.0, 0, instance=INSTANCE)
    assert ideal.outcome == "applied" and ideal.gap < 1e-6, ideal
    assert ideal.airspeed_excursion_m_s < 0.01 and ideal.dihedral_excursion_deg < 0.01
    noisy = services_one_run(tmp_path, 0.01, 0, instance=INSTANCE)
    print(ideal, noisy)
    assert noisy.outcome.startswith(("rejected: ", "refused: ", "applied")), noisy
    if noisy.outcome == "applied":
        assert noisy.gap <= 1e-3
    else:
        assert len(noisy.outcome) > len("rejected: ") + 5 and noisy.gap < 1e-8
    assert 0.0 < noisy.dihedral_excursion_deg < 0.5 and noisy.airspeed_excursion_m_s < 0.5


def test_the_services_ladder_cli_refuses_bad_arguments_with_a_message(capsys):
    for bad in (["--seeds", "0"], ["--scales", "-1"], ["--scales", "nan"], ["--algorithm", "3"],
                ["--method", "oe", "--algorithm", "2"], ["--method", "x"], ["--first-seed", "-1"],
                ["--set", "HOLD_EST"], ["--set", "=1"], ["--set", "HOLD_EST=x"]):
        with pytest.raises(SystemExit) as exc:
            services_main(bad)
        assert exc.value.code == 2
        assert "error" in capsys.readouterr().err
