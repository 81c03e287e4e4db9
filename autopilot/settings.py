"""The core's ``ControlSettings`` derived from the autopilot's parameters (defined once in
``autopilot.parameters``); the one place where parameter units (SI airspeeds) become the
learner's (ft/s)."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from autopilot.core import ControlSettings
from autopilot.parameters import AUG_STATE_NAMES
from hfa_bus.units import M_TO_FT


def control_settings(values: Mapping[str, float], *, seed: int = 0,
                     baseline_K: np.ndarray | None = None) -> ControlSettings:
    """ControlSettings from parameter ``values`` (``ParameterStore.values()``); Algorithm 2
    takes its own window and lowest excitation frequency (``IRL_A2_*``, ``EXC_A2_*``)."""
    algorithm = int(values["IRL_ALGO"])
    return ControlSettings(
        algorithm=algorithm,
        q_diag=tuple(float(values[f"LQR_Q_{s}"]) for s in AUG_STATE_NAMES),
        r_diag=(float(values["LQR_R_AO"]), float(values["LQR_R_EC"])),
        k0_integral=(float(values["IRL_K0_I0"]), float(values["IRL_K0_I1"])),
        k0_climb=(float(values["IRL_K0_H0"]), float(values["IRL_K0_H1"])),
        learn_from_k0=bool(values.get("IRL_FROM_K0", 0)),
        excitation_rms=float(values["EXC_RMS"]),
        band_rad_s=(float(values["EXC_W_MIN" if algorithm == 1 else "EXC_A2_W_MIN"]),
                    float(values["EXC_W_MAX"])),
        n_sines=int(values["EXC_NSINES"]),
        window_s=float(values["IRL_WINDOW" if algorithm == 1 else "IRL_A2_WINDOW"]),
        interval_s=float(values["IRL_DT"]),
        observer_pole=float(values["IRL_OBS_POLE"]),
        airspeed_min_ft_s=float(values["AS_MIN"]) * M_TO_FT,
        airspeed_max_ft_s=float(values["AS_MAX"]) * M_TO_FT,
        setpoint_slew_ft_s2=float(values.get("AS_SLEW", 0.0)) * M_TO_FT,
        svf_rad_s=float(values.get("IRL_SVF_W", 0.0)),
        max_disagreement=float(values.get("IRL_CONF", 0.05)),
        refine_stages=int(values.get("IRL_REFINE", 1)),
        a2_model_cost=bool(values.get("IRL_A2_COST", 0)),
        a2_model_k0=bool(values.get("IRL_A2_K0", 0)),
        method=int(values.get("IRL_METHOD", 0)),
        oe_excitation_rms=float(values.get("OE_EXC_RMS", 1e-3)),
        oe_w_min_rad_s=float(values.get("OE_W_MIN", 0.2)),
        oe_window_s=float(values.get("OE_WINDOW", 240.0)),
        oe_gap_s=float(values.get("OE_GAP", 30.0)),
        oe_max_gap=float(values.get("OE_MAX_GAP", 1e-2)),
        hold_estimator=bool(values.get("HOLD_EST", 0)),
        hold_estimator_q=float(values.get("HOLD_EST_Q", 1.0)),
        seed=seed,
        baseline_K=baseline_K,
    )
