"""What the autopilot's core needs to know, in the learner's units (ft, s, rad).

``ControlSettings`` is built from the parameter table (``autopilot.parameters.PARAMETERS``, the
one source of every default a ground station can set): :meth:`ControlSettings.from_parameters`
maps the table's names onto the core's fields, and a default-constructed ``ControlSettings()``
is the same object as the one built from the table's defaults (``tests/unit/autopilot/
test_settings.py``). This is the one place where parameter units (SI airspeeds) become the
learner's (ft/s). Fields that are no parameter (the steadiness and excursion limits, the
actuator limits) have their only default here.

The learner's shape: the full state learner sees ``x_c = [V, alpha, h, theta, q, eta, eta_dot]``
(the paper's x_p with the altitude kept, ``docs/theory/irl.md`` section 1) and augments it with
the tracking error e (n_z = 8); Algorithm 2 sees ``z_bar = [zeta_u'; zeta_y'; e]`` of its
order-``A2_ORDER`` filters (n_z = 2*6 + 6 + 1 = 19).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from autopilot.boundary import LEARNER_STATE_IDX
from autopilot.parameters import AUG_STATE_NAMES, PARAMETERS
from hfa_bus.units import M_TO_FT

N_STATES = len(LEARNER_STATE_IDX)
"""Plant states the learner sees: x_c = [V, alpha, h, theta, q, eta, eta_dot]."""
N_CTRL = 2
"""Inputs the learner drives: u_p = [delta_ao, delta_ec]."""
A2_ORDER = 6
"""Algorithm 2's filter order: the paper's 6-state design model (no h). With the altitude
(order 7) the 297-column data were rank deficient (294..296): h is barely observable
from V (the parameterization's M_bar has condition 4e7)."""
FILTER_REALIZATION = "scaled_companion"
"""Algorithm 2's filter form: about 1e4x better conditioned data than a chain of lags."""
METHOD_IRL = 0
"""``IRL_METHOD`` 0: the paper's IRL (Algorithm 1 or 2 by ``IRL_ALGO``)."""
METHOD_OE = 1
"""``IRL_METHOD`` 1: output error on antithetic windows (``autopilot.methods.output_error``)."""

DEFAULT_VALUES: Mapping[str, float] = MappingProxyType({d.name: d.default for d in PARAMETERS})
"""Every parameter's default, from the table."""


def _fields_from_parameters(v: Mapping[str, float]) -> dict:
    """The ``ControlSettings`` fields that parameters set, from a complete ``values`` map.

    Algorithm 2 takes its own window and lowest excitation frequency (``IRL_A2_WINDOW``,
    ``EXC_A2_W_MIN``)."""
    a1 = int(v["IRL_ALGO"]) == 1
    return dict(
        algorithm=int(v["IRL_ALGO"]),
        q_diag=tuple(float(v[f"LQR_Q_{s}"]) for s in AUG_STATE_NAMES),
        r_diag=(float(v["LQR_R_AO"]), float(v["LQR_R_EC"])),
        k0_integral=(float(v["IRL_K0_I0"]), float(v["IRL_K0_I1"])),
        k0_climb=(float(v["IRL_K0_H0"]), float(v["IRL_K0_H1"])),
        learn_from_k0=bool(v["IRL_FROM_K0"]),
        excitation_rms=float(v["EXC_RMS"]),
        band_rad_s=(float(v["EXC_W_MIN" if a1 else "EXC_A2_W_MIN"]), float(v["EXC_W_MAX"])),
        n_sines=int(v["EXC_NSINES"]),
        window_s=float(v["IRL_WINDOW" if a1 else "IRL_A2_WINDOW"]),
        interval_s=float(v["IRL_DT"]),
        observer_pole=float(v["IRL_OBS_POLE"]),
        airspeed_min_ft_s=float(v["AS_MIN"]) * M_TO_FT,
        airspeed_max_ft_s=float(v["AS_MAX"]) * M_TO_FT,
        setpoint_slew_ft_s2=float(v["AS_SLEW"]) * M_TO_FT,
        svf_rad_s=float(v["IRL_SVF_W"]),
        max_disagreement=float(v["IRL_CONF"]),
        refine_stages=int(v["IRL_REFINE"]),
        a2_model_cost=bool(v["IRL_A2_COST"]),
        a2_model_k0=bool(v["IRL_A2_K0"]),
        method=int(v["IRL_METHOD"]),
        oe_excitation_rms=float(v["OE_EXC_RMS"]),
        oe_w_min_rad_s=float(v["OE_W_MIN"]),
        oe_window_s=float(v["OE_WINDOW"]),
        oe_gap_s=float(v["OE_GAP"]),
        oe_max_gap=float(v["OE_MAX_GAP"]),
        hold_estimator=bool(v["HOLD_EST"]),
        hold_estimator_q=float(v["HOLD_EST_Q"]),
    )


_D = _fields_from_parameters(DEFAULT_VALUES)


@dataclass(frozen=True)
class ControlSettings:
    """Everything the core needs, in the learner's imperial units.

    The defaults of the parameter-backed fields are the table's (see the module docstring;
    each field's meaning is its parameter's description in ``docs/reference/parameters.md``).
    """

    algorithm: int = _D["algorithm"]
    q_diag: tuple[float, ...] = _D["q_diag"]
    r_diag: tuple[float, ...] = _D["r_diag"]
    k0_integral: tuple[float, float] = _D["k0_integral"]
    k0_climb: tuple[float, float] = _D["k0_climb"]
    """K0's entries on h' (rad/s per ft/s): without them the integral-only K0 leaves the
    altitude mode unstable (+2.3e-4 1/s at 5 deg); with 5e-4 on delta_ec it is -7.1e-3."""
    learn_from_k0: bool = _D["learn_from_k0"]
    """The paper's protocol: a learning run's first episode flies K0, not the gain in use."""
    excitation_rms: float = _D["excitation_rms"]
    band_rad_s: tuple[float, float] = _D["band_rad_s"]
    n_sines: int = _D["n_sines"]
    window_s: float = _D["window_s"]
    interval_s: float = _D["interval_s"]
    observer_pole: float = _D["observer_pole"]
    airspeed_min_ft_s: float = _D["airspeed_min_ft_s"]
    airspeed_max_ft_s: float = _D["airspeed_max_ft_s"]
    max_disagreement: float = _D["max_disagreement"]
    """Confidence check (``learning/confidence.py``): a gain whose data's halves disagree
    by more than this (relative) is not applied; 0 skips the check."""
    excursion_airspeed_ft_s: float = 0.5 * M_TO_FT
    excursion_eta_rad: float = math.radians(0.5)
    """An excitation that takes V or the dihedral this far from where it started is
    stopped and the run rejected (the learning assumes a small motion about one point)."""
    svf_rad_s: float = _D["svf_rad_s"]
    """State-variable filters' corner (``learning/state_filters.py``): 0 uses them only
    when the sensors leave derivatives out (then at ``z_sources.SVF_DEFAULT_RAD_S``)."""
    center_data: bool = False
    """Remove each data column's mean before the solve (noisy sensors: the noise variance
    is a constant offset of every ``int z (x) z`` row, and the identity holds for
    differences of rows)."""
    setpoint_slew_ft_s2: float = _D["setpoint_slew_ft_s2"]
    """How fast the speed reference moves to a new setpoint (0: at once). The flexible
    wing swings with speed changes: at 5 deg a 1.5 m/s step moves the dihedral to
    -15 deg for a moment, the same change over 15 s to about 1 deg."""
    steady_error_ft_s: float = 0.05
    steady_rate_ft_s2: float = 0.02
    steady_ratio: float = 1.0
    """Steady for learning (``autopilot.guards``): the mean of every monitored entry of
    z over ``steady_time_s`` within this many times the rms the episode's excitation will
    cause in it (and |e|, |V'| within the absolute limits above). After an in-flight trim
    move the climb and dihedral rates settle for minutes; learning during that fails."""
    steady_time_s: float = 10.0
    steady_blocks: int = 5
    """The steady window is checked in this many blocks (each block's means within the
    limits): a slow oscillating transient has a small rate near its turning points."""
    u_lower: tuple[float, float] = (-0.2, -1.0)
    u_upper: tuple[float, float] = (0.2, 1.0)
    refine_stages: int = _D["refine_stages"]
    settle_s: float = 2.0
    seed: int = 0
    a2_model_cost: bool = _D["a2_model_cost"]
    """Algorithm 2: the paper's Q_bar = M_bar^T Q M_bar (needs the model) instead of the
    model-free cost on e."""
    a2_model_k0: bool = _D["a2_model_k0"]
    """Algorithm 2: K_bar0 = K_lqr(Q, 100 R) M_bar (needs the model) instead of the
    integral-only K0."""
    method: int = _D["method"]
    """``METHOD_IRL`` or ``METHOD_OE`` (or a method registered in ``autopilot.methods``)."""
    oe_excitation_rms: float = _D["oe_excitation_rms"]
    oe_w_min_rad_s: float = _D["oe_w_min_rad_s"]
    """Output error's excitation: rms per input and lowest frequency (the highest is
    ``band_rad_s``'s); the tones below 0.5 rad/s move the dihedral most, and carry what
    the gain needs (``parameters.py``)."""
    oe_window_s: float = _D["oe_window_s"]
    oe_gap_s: float = _D["oe_gap_s"]
    oe_max_gap: float = _D["oe_max_gap"]
    """Output error: each window's length, the quiet gap between them, and the bar on the
    new gain's expected cost gap over the fit's uncertainty (``learning.antithetic``)."""
    hold_estimator: bool = _D["hold_estimator"]
    """The hold's z from a Kalman filter of every sensor (``hold_estimator.py``) instead of
    the measured (or state-filtered) derivatives: on noisy sensors the integrated noise
    of V' and h' otherwise wanders the dihedral (Algorithm 1 with a design model only)."""
    hold_estimator_q: float = _D["hold_estimator_q"]
    """Its process noise, times ``hold_estimator.PROCESS_STD``."""
    baseline_K: np.ndarray | None = field(default=None, compare=False)
    m_bar: np.ndarray | None = field(default=None, compare=False)
    """Algorithm 2: the model's M_bar of Lemma 2 (z = M_bar z_bar; ``baseline.with_model``)."""
    k0_model: np.ndarray | None = field(default=None, compare=False)
    """The model-based K_bar0 when ``a2_model_k0`` (filled by ``baseline.with_model``)."""
    factory_K: np.ndarray | None = field(default=None, compare=False)
    """Algorithm 1's factory gain (``baseline.factory_gain``); None without a model."""
    oe_model: tuple | None = field(default=None, compare=False)
    """``(A, B, C)`` of the packaged control model: output error's start (``with_model``)."""

    @classmethod
    def from_parameters(cls, values: Mapping[str, float], **fields) -> ControlSettings:
        """Settings from parameter ``values`` (``ParameterStore.values()``; a name left out
        takes the table's default) plus the non-parameter ``fields`` given."""
        unknown = set(values) - set(DEFAULT_VALUES)
        if unknown:
            raise ValueError(f"unknown parameters: {', '.join(sorted(unknown))}")
        return cls(**_fields_from_parameters({**DEFAULT_VALUES, **values}), **fields)

    @property
    def run_excitation_rms(self) -> float:
        """The excitation a learning run flies (the method's own)."""
        return self.oe_excitation_rms if self.method == METHOD_OE else self.excitation_rms

    def n_z(self) -> int:
        """Entries of the law's z: 8 (Algorithm 1) or 19 (Algorithm 2)."""
        return N_STATES + 1 if self.algorithm == 1 else N_CTRL * A2_ORDER + A2_ORDER + 1

    def a2_q_diag(self) -> tuple[float, ...]:
        """Algorithm 2's weights on the design model's z = [x_p'; e] (no h' entry)."""
        h = LEARNER_STATE_IDX.index(2)
        return self.q_diag[:h] + self.q_diag[h + 1:]


def control_settings(values: Mapping[str, float], *, seed: int = 0,
                     baseline_K: np.ndarray | None = None) -> ControlSettings:
    """``ControlSettings.from_parameters(values)`` with the run's seed and baseline gain."""
    return ControlSettings.from_parameters(values, seed=seed, baseline_K=baseline_K)
