"""The autopilot's parameters, defined once, and the store that validates and persists them.

Every parameter the autopilot has is one :class:`ParamDef` in :data:`PARAMETERS`: name (at most
16 characters, the MAVLink limit), type (INT32 or REAL32, the two types every ground station can
set), default, bounds, unit, description and whether a ground station may write it. The MAVLink
parameter protocol, the docs and the checks all derive from this table.

Units: airspeeds are SI (m/s) because that is what MAVLink commands carry. The learning settings
(LQR weights, gains) live in the learner's own unit system (ft, s, rad; the seed paper and the
VFA model are imperial), stated in each ``unit``; the augmented state is
``z = [V', alpha', h', theta', q', eta', eta_dot', e]`` (docs/theory/irl.md section 1, seed paper
eq. (16), with the altitude kept: ``autopilot.core``) and the input
``v = u' = [delta_ao', delta_ec']``, so ``K`` is 2 x 8 with ``v = -K z``.

:class:`ParameterStore` is thread-safe: the MAVLink endpoint and the autopilot core may call it
from different threads. Listeners run after the lock is released, on the caller's thread.
"""

from __future__ import annotations

import enum
import math
import threading
from collections.abc import Callable, Iterable
from dataclasses import dataclass

from autopilot.state_store import StateStore, StateStoreError

RECORD_NAME = "parameters"
TRIM_AIRSPEED_M_S = 68.0 * 0.3048  # VFA trim 68 ft/s (docs/theory/vfa-model.md) = 20.7264 m/s
N_AUG_STATES = 8  # [V, alpha, h, theta, q, eta, eta_dot, e_I]
N_INPUTS = 2  # [delta_ao, delta_ec]
AUG_STATE_NAMES = ("V", "ALPHA", "H", "THETA", "Q", "ETA", "ETADOT", "EI")


class ParamType(enum.IntEnum):
    """Parameter value type; the values equal MAVLink's MAV_PARAM_TYPE numbers."""

    INT32 = 6
    REAL32 = 9


class LearningStatus(enum.IntEnum):
    """Where a learning run is, as ground stations see it: the value of the read-only
    ``IRL_STATUS`` parameter and of ``VehicleSnapshot.learning_phase``; APPLIED / REJECTED /
    IDLE end a run. The run spans its stages (between two it is WAITING_STEADY again), unlike
    ``hfa_bus.LearningPhase``, one episode's phase on the bus."""

    IDLE = 0
    WAITING_STEADY = 1
    EXCITING = 2
    SOLVING = 3
    APPLIED = 4
    REJECTED = 5

    @property
    def active(self) -> bool:
        """The run is going on (a learn command's final ack waits for the end)."""
        return self in (LearningStatus.WAITING_STEADY, LearningStatus.EXCITING,
                        LearningStatus.SOLVING)


@dataclass(frozen=True)
class ParamDef:
    """One parameter: the single definition the protocol, docs and checks derive from."""

    name: str
    type: ParamType
    default: float
    minimum: float
    maximum: float
    unit: str
    description: str
    read_only: bool = False

    def __post_init__(self) -> None:
        if not 0 < len(self.name) <= 16 or not self.name.isascii():
            raise ValueError(f"parameter name {self.name!r} must be 1..16 ASCII characters")
        if not (self.minimum <= self.default <= self.maximum):
            raise ValueError(f"{self.name}: default {self.default} outside bounds")
        if self.type is ParamType.INT32 and not all(
            float(v).is_integer() for v in (self.default, self.minimum, self.maximum)
        ):
            raise ValueError(f"{self.name}: INT32 default and bounds must be integers")

    def coerce(self, value: float) -> float | int:
        """The stored form of ``value``: int for INT32 (rounded), float for REAL32."""
        return int(round(value)) if self.type is ParamType.INT32 else float(value)


def gain_name(row: int, col: int) -> str:
    """Name of learned-gain entry K[row, col] (row: input 0..1, col: state 0..7)."""
    return f"IRL_K{row}_{col}"


def _r(name, default, lo, hi, unit, text, ro=False) -> ParamDef:
    return ParamDef(name, ParamType.REAL32, default, lo, hi, unit, text, ro)


def _i(name, default, lo, hi, unit, text, ro=False) -> ParamDef:
    return ParamDef(name, ParamType.INT32, default, lo, hi, unit, text, ro)


# Cost weights on z = [x_p'; e] and v (the paper's Table 2 is missing from our copy): Q = I,
# R = 100 I. Why not the learning library's reference R = 10 I: Algorithm 2's output-feedback
# law K M_bar (Lemma 2) rests on the eta = 5 deg model; after a +5 ft/s step the dihedral of
# the nonlinear VFA moves from +5 to about -4 deg, and with R = 10 I that loop departs (with
# the learned and with the model-based gain alike), with R = 100 I it settles in 4.3 s like
# the state feedback. Algorithm 1 learns as well with it (cost gap 5e-8 over the bus).
# Measured through the services (tests/integration/services).
_Q_DEFAULTS = (1.0, 1.0, 0.3, 1.0, 1.0, 1.0, 1.0, 1.0)
_R_DEFAULTS = (100.0, 100.0)
_Q_UNITS = ("(ft/s^2)^-2", "(rad/s)^-2", "(ft/s)^-2", "(rad/s)^-2", "(rad/s^2)^-2", "(rad/s)^-2",
            "(rad/s^2)^-2", "(ft/s)^-2")
# K0 (seed paper Remark 11's K0 = 0 is not admissible, docs/theory/irl.md section 1): [0.006, 0.005]
# rad/ft on e and [0, 5e-4] rad/ft on h' (climb-rate damping on the centre elevator) make
# A - B K0 Hurwitz on the eta = 5 deg control model (largest real part -7.1e-3 1/s; stable
# from 3 to 7 deg). Integral action alone leaves the altitude mode unstable (+2.3e-4 1/s):
# the 6-state design model without h hid that. Found by grid searches over the entries.
_K0_DEFAULTS = (0.006, 0.005)
_K0_CLIMB_DEFAULTS = (0.0, 5e-4)

PARAMETERS: tuple[ParamDef, ...] = (
    # The airframe's speed envelope at constant thrust (the velocity hold flies only the
    # outer aileron and centre elevator; thrust stays at its engagement value), measured on
    # the nonlinear VFA with the factory gain, 600 s at each setpoint from the trims at 0,
    # 5, 10, 15 deg: from 20.73 to 22.5 m/s every setpoint is held with the surfaces inside
    # their limits. Slower than the trim speed the dihedral folds (to -30 deg with the outer
    # aileron on its -0.2 rad stop) at 0-5 deg already 0.1 m/s below; 23 m/s departs at
    # 0 deg. Wider limits are the user's to set.
    _r("AS_MIN", TRIM_AIRSPEED_M_S, 5.0, 40.0, "m/s", "Lowest airspeed setpoint accepted"),
    _r("AS_MAX", 22.5, 5.0, 60.0, "m/s", "Highest airspeed setpoint accepted"),
    # A setpoint is approached at this rate: the flexible wing swings with speed changes (at
    # 5 deg a 1.5 m/s step takes the dihedral to 2 deg for a moment, at 0.2 m/s^2 to 3 deg).
    _r("AS_SLEW", 0.2, 0.0, 10.0, "m/s/s", "Airspeed reference slew rate (0: steps)"),
    _r("AS_CRUISE", TRIM_AIRSPEED_M_S, 5.0, 60.0, "m/s",
       "Cruise airspeed (DO_CHANGE_SPEED -2 returns here); trim 68 ft/s"),
    *(_r(f"LQR_Q_{s}", q, 0.0, 1e6, u, f"LQR state weight Q[{k},{k}] on {s}' (eq. 16 cost)")
      for k, (s, q, u) in enumerate(zip(AUG_STATE_NAMES, _Q_DEFAULTS, _Q_UNITS, strict=True))),
    _r("LQR_R_AO", _R_DEFAULTS[0], 1e-6, 1e6, "(rad/s)^-2", "LQR input weight R[0,0] on delta_ao'"),
    _r("LQR_R_EC", _R_DEFAULTS[1], 1e-6, 1e6, "(rad/s)^-2", "LQR input weight R[1,1] on delta_ec'"),
    # Excitation and window of the sampled-data protocol (100 Hz control, 2.5 ms bursts),
    # measured on the nonlinear VFA at eta = 5 deg, repeated runs from the gain in use
    # (docs/learning/algorithm1.md): the band must reach below the phugoid
    # (0.75 rad/s). Above it V' and h' move together (V' ~ -(g/V) h', energy exchange) and
    # the data are nearly collinear: from 2 rad/s the condition number reached 4e5 and the
    # cost gap 6e-5; from 0.2 rad/s, 30 runs in a row stayed within 2e-7. The error is the
    # plant's nonlinearity (proportional to the rms) times that conditioning: 3e-7 rad/s
    # gave gaps up to 9e-6, 1e-7 up to 2e-7, 3e-8 up to 3e-8.
    _r("EXC_RMS", 3e-8, 0.0, 0.05, "rad/s", "Excitation rms per input channel (on v)"),
    _r("EXC_W_MIN", 0.2, 0.01, 500.0, "rad/s", "Lowest excitation frequency"),
    _r("EXC_W_MAX", 30.0, 0.01, 500.0, "rad/s", "Highest excitation frequency"),
    _i("EXC_NSINES", 50, 1, 500, "", "Sinusoids per excitation channel"),
    _r("IRL_WINDOW", 20.8, 1.0, 120.0, "s", "Learning data window N*dT (longer if needed)"),
    # Algorithm 2 (measured on the nonlinear VFA through the autopilot's loop, 5 seeds): its
    # 228 unknowns need the phugoid (0.75 rad/s) in the data and several of its periods:
    # from 0.2 rad/s over 41.6 s the data condition drops from ~2e9 (20.8 s) to ~6e7 and
    # the cost gaps from 1e-4..6e-2 (one seed rejected) to 2e-7..5e-5; from 2 rad/s one
    # seed in five is rejected. Repeated runs (20 in a row from the gain in use) need more:
    # the 6th-order filters cannot represent the altitude (with 7th-order ones the data are
    # singular, condition 2e15: h is barely observable from V), and its effect biases each
    # run by an amount that depends on the excitation; the linear plant with the h column
    # zeroed learns within 2e-6 every time. A longer window averages it: worst gap over 20
    # runs 9.5e-3 with 41.6 s, 1.9e-4 with 62.4 s, 1.0e-4 with 83.2 s (nonlinear plant).
    _r("IRL_A2_WINDOW", 62.4, 1.0, 240.0, "s", "Algorithm 2 data window N*dT"),
    _r("EXC_A2_W_MIN", 0.2, 0.01, 500.0, "rad/s", "Algorithm 2 lowest excitation frequency"),
    _r("IRL_DT", 0.05, 0.001, 1.0, "s", "Learning interval dT (whole control steps)"),
    # One episode per run: each starts from the gain in use, which after the factory gain
    # is already near the optimum (a refinement helped only the slow K0 of the paper).
    _i("IRL_REFINE", 0, 0, 5, "", "Refinement episodes from the learned gain per run"),
    _i("CTRL_BASELINE", 0, 0, 1, "", "1: fly the model-based LQR-PI baseline gain"),
    # Noisy sensors (autopilot/learning/state_filters.py, confidence.py): the filters turn
    # on by themselves when the sensors leave derivatives out.
    _r("IRL_SVF_W", 0.0, 0.0, 200.0, "rad/s",
       "State-variable filter corner (0: only without measured derivatives)"),
    _r("IRL_CONF", 0.05, 0.0, 10.0, "", "Largest disagreement of a gain's data halves (0 off)"),
    _i("IRL_ALGO", 1, 1, 2, "", "1 full-state (Algorithm 1), 2 output feedback (Algorithm 2)"),
    # Learning on noisy sensors (autopilot/learning/antithetic.py; docs/learning/output-error.md):
    # the paper's IRL needs near-perfect sensors. Output error on two mirrored windows,
    # measured on the nonlinear VFA at 5 deg with the typical sensors scaled, 10 seeds:
    # 2 x 240 s at 1e-3 rad/s over 0.2-5 rad/s gave every gain within 1.7e-4 (1/100 of
    # typical) and 5.1e-3 (1/10); 2 x 120 s left one run in ten over each bar. That
    # excitation moves the dihedral up to 0.43 deg, most of it from its lowest tones, but
    # they carry what the gain needs: offline at 1/10 over 0.5-5 rad/s, at 1e-3 the fit's
    # own confidence rejected 1 run of 2; at 2e-3 it moved the dihedral 0.07-0.2 deg,
    # rejected 2 of 6 and applied one gain 1.4e-2 from the optimum (over the 1e-2 bar: the
    # slow modes, fitted from too little, are off by more than the fit's covariance says).
    _i("IRL_METHOD", 0, 0, 1, "", "0 the paper's IRL, 1 output error on +w/-w windows"),
    _r("OE_EXC_RMS", 1e-3, 1e-6, 0.01, "rad/s", "Output error: excitation rms per input"),
    _r("OE_W_MIN", 0.2, 0.01, 50.0, "rad/s", "Output error: lowest excitation frequency"),
    _r("OE_WINDOW", 240.0, 10.0, 600.0, "s", "Output error: each of the two windows"),
    _r("OE_GAP", 30.0, 0.0, 300.0, "s", "Output error: quiet time between the windows"),
    _r("OE_MAX_GAP", 1e-2, 1e-6, 1.0, "", "Output error: bar on the gain's expected cost gap"),
    _i("HOLD_EST", 0, 0, 1, "", "Hold's z: 0 measured, 1 Kalman filter of all sensors"),
    _r("HOLD_EST_Q", 1.0, 1e-4, 1e4, "", "Hold filter: process noise, times the default"),
    _r("IRL_OBS_POLE", -5.0, -50.0, -0.1, "rad/s", "Algorithm 2 observer pole (all at this)"),
    # Algorithm 2's cost and initial gain. Model-based by default: on the nonlinear VFA the
    # model-free cost on e gives an indefinite P_0 (rejected) in 3 of 5 seeds and the
    # integral-only K0's slow loop gives data that fail in 5 of 5 (measured as above); the
    # packaged design model supplies M_bar (Lemma 2), as in the paper.
    _i("IRL_A2_COST", 1, 0, 1, "", "Algorithm 2 cost: 0 on e (model-free), 1 paper M'QM"),
    _i("IRL_A2_K0", 1, 0, 1, "", "Algorithm 2 K0: 0 integral-only, 1 LQR(Q,100R) M (model)"),
    _r("IRL_K0_I0", _K0_DEFAULTS[0], -10.0, 10.0, "rad/ft", "Initial gain K0 on e, delta_ao"),
    _r("IRL_K0_I1", _K0_DEFAULTS[1], -10.0, 10.0, "rad/ft", "Initial gain K0 on e, delta_ec"),
    _r("IRL_K0_H0", _K0_CLIMB_DEFAULTS[0], -1.0, 1.0, "rad/ft", "K0 on climb rate h', delta_ao"),
    _r("IRL_K0_H1", _K0_CLIMB_DEFAULTS[1], -1.0, 1.0, "rad/ft", "K0 on climb rate h', delta_ec"),
    _i("IRL_FROM_K0", 0, 0, 1, "",
       "1: a run's first episode flies K0 (paper); 0: the gain in use"),
    # Algorithm 2 learns K_bar (2 x 19, in learned_gain.json); these show K_bar M_bar^+.
    *(_r(gain_name(i, j), 0.0, -1e6, 1e6, "learner units", f"Learned gain K[{i},{j}]", True)
      for i in range(N_INPUTS) for j in range(N_AUG_STATES)),
    _i("IRL_K_VALID", 0, 0, 1, "", "1 when a learned gain is stored", True),
    _i("IRL_STATUS", 0, 0, 5, "", "Learning phase: 0 idle 1 wait 2 excite 3 solve 4 ok 5 rej",
       True),
    _i("IRL_ITERS", 0, 0, 1000000, "", "Policy iterations of the last learning run", True),
    _r("IRL_ERR", 0.0, 0.0, 1e30, "", "Last run's convergence error ||P_i - P_i-1||", True),
    # Simulation parameters (as ArduPilot SITL's SIM_*): forwarded to a simulated plant.
    _r("SIM_ETA_DEG", 5.0, 0.0, 40.0, "deg",
       "Simulated plant's trim dihedral: set to move it in flight"),
    _i("SIM_SENSORS", 0, 0, 1, "", "Simulated plant's sensor set: 0 ideal, 1 typical"),
    _r("SIM_SNS_SCALE", 1.0, 0.0, 100.0, "", "Simulated plant's sensor noise scale"),
    _r("TEL_SYS_HZ", 1.0, 0.0, 50.0, "Hz", "SYS_STATUS stream rate (0 off)"),
    _r("TEL_HUD_HZ", 4.0, 0.0, 50.0, "Hz", "VFR_HUD stream rate (0 off)"),
    _r("TEL_ATT_HZ", 10.0, 0.0, 50.0, "Hz", "ATTITUDE stream rate (0 off)"),
    _r("TEL_POS_HZ", 4.0, 0.0, 50.0, "Hz", "GLOBAL_POSITION_INT stream rate (0 off)"),
    _r("TEL_GPS_HZ", 1.0, 0.0, 50.0, "Hz", "GPS_RAW_INT stream rate (0 off)"),
    _r("TEL_TIME_HZ", 1.0, 0.0, 50.0, "Hz", "SYSTEM_TIME stream rate (0 off)"),
    _r("TEL_EXT_HZ", 1.0, 0.0, 50.0, "Hz", "EXTENDED_SYS_STATE stream rate (0 off)"),
    _r("TEL_NVF_HZ", 2.0, 0.0, 50.0, "Hz", "NAMED_VALUE_FLOAT stream rate (0 off)"),
)

# Pairs (low, high) that must stay ordered, plus the cruise inside the airspeed bounds.
_ORDERED = (("AS_MIN", "AS_MAX"), ("AS_MIN", "AS_CRUISE"), ("AS_CRUISE", "AS_MAX"),
            ("EXC_W_MIN", "EXC_W_MAX"), ("EXC_A2_W_MIN", "EXC_W_MAX"))


@dataclass(frozen=True)
class SetResult:
    """Outcome of a set: ``ok``, the value now stored, and why not when refused."""

    ok: bool
    value: float | int
    reason: str = ""
    changed: bool = False


Listener = Callable[[str, float | int], None]


class ParameterStore:
    """Typed, bounded parameter values with atomic persistence and change listeners.

    Parameters
    ----------
    store : StateStore or None
        Where values persist (record ``"parameters"``); None keeps them in memory only.
    definitions : iterable of ParamDef
        Defaults to :data:`PARAMETERS`.

    Values are validated on every set (known name, finite, within bounds, ordering rules,
    read-only) and a refused set leaves everything as it was. ``load_error`` reports a corrupt or
    unusable stored file (the file itself is kept aside by the StateStore).
    """

    def __init__(self, store: StateStore | None = None,
                 definitions: Iterable[ParamDef] = PARAMETERS):
        self._defs = tuple(definitions)
        self._by_name = {d.name: d for d in self._defs}
        if len(self._by_name) != len(self._defs):
            raise ValueError("duplicate parameter names")
        self._index = {d.name: i for i, d in enumerate(self._defs)}
        self._values: dict[str, float | int] = {d.name: d.coerce(d.default) for d in self._defs}
        self._lock = threading.RLock()
        self._listeners: list[Listener] = []
        self._store = store
        self.load_error = ""
        self.save_error = ""
        if store is not None:
            self._load()

    # --- reading -------------------------------------------------------------------------
    @property
    def definitions(self) -> tuple[ParamDef, ...]:
        return self._defs

    def __len__(self) -> int:
        return len(self._defs)

    def __contains__(self, name: str) -> bool:
        return name in self._by_name

    def definition(self, name: str) -> ParamDef:
        return self._by_name[name]

    def index(self, name: str) -> int:
        return self._index[name]

    def name_at(self, index: int) -> str | None:
        return self._defs[index].name if 0 <= index < len(self._defs) else None

    def get(self, name: str) -> float | int:
        with self._lock:
            return self._values[name]

    def values(self) -> dict[str, float | int]:
        with self._lock:
            return dict(self._values)

    # --- writing -------------------------------------------------------------------------
    def add_listener(self, listener: Listener) -> None:
        """Call ``listener(name, value)`` after every change (GCS or internal)."""
        with self._lock:
            self._listeners.append(listener)

    def set(self, name: str, value: float) -> SetResult:
        """Set from outside (a ground station): read-only parameters are refused."""
        return self._set_many({name: value}, allow_read_only=False)

    def set_internal(self, name: str, value: float) -> SetResult:
        """Set from the autopilot itself (learned gains, learning status): read-only allowed."""
        return self._set_many({name: value}, allow_read_only=True)

    def set_many_internal(self, values: dict[str, float]) -> SetResult:
        """Set several values at once, all or nothing (e.g. the 14 learned-gain entries)."""
        return self._set_many(values, allow_read_only=True)

    def set_internal_if(self, name: str, value: float, expected: float) -> SetResult:
        """``set_internal`` only if ``name`` still holds ``expected`` (compare and set,
        under the store's lock): a writer that mirrors something into a parameter must not
        overwrite a ground station's write it has not seen yet (its listener runs after the
        store has taken the value, so a check before ``set_internal`` leaves a window)."""
        return self._set_many({name: value}, allow_read_only=True, expected={name: expected})

    def _check(self, d: ParamDef, value: object, allow_read_only: bool) -> str:
        if d.read_only and not allow_read_only:
            return f"{d.name} is read-only"
        if isinstance(value, bool) or not isinstance(value, int | float):
            return f"{d.name}: value is not a number"
        if not math.isfinite(value):
            return f"{d.name}: value is not finite"
        if not d.minimum <= value <= d.maximum:
            return f"{d.name}: {value:g} outside [{d.minimum:g}, {d.maximum:g}] {d.unit}".rstrip()
        if d.type is ParamType.INT32 and abs(value - round(value)) > 1e-6:
            return f"{d.name}: {value:g} is not an integer"
        return ""

    def _set_many(self, values: dict[str, float], allow_read_only: bool,
                  expected: dict[str, float] | None = None) -> SetResult:
        first = next(iter(values), "")
        for name in (*values, *(expected or ())):
            if name not in self._by_name:
                return SetResult(False, float("nan"), f"unknown parameter {name!r}")
        with self._lock:
            current = self._values.get(first, float("nan"))
            for name, value in (expected or {}).items():
                if self._values[name] != value:
                    return SetResult(False, current, f"{name} changed meanwhile")
            proposal = dict(self._values)
            for name, value in values.items():
                d = self._by_name[name]
                reason = self._check(d, value, allow_read_only)
                if reason:
                    return SetResult(False, self._values[first], reason)
                proposal[name] = d.coerce(value)
            for lo, hi in _ORDERED:
                if lo in proposal and hi in proposal and proposal[lo] > proposal[hi]:
                    return SetResult(False, current, f"{lo} must not exceed {hi}")
            changed = {n: proposal[n] for n in values if proposal[n] != self._values[n]}
            if changed:
                previous = self._values
                self._values = proposal
                # Read-only outputs (learned-gain mirror, learning status) are the
                # autopilot's own, rebuilt at start-up from the learned gain: writing the
                # file (with an fsync) for them would put disk I/O on the learning's
                # hand-off for nothing. They are stored with the next writable change.
                outputs_only = all(self._by_name[n].read_only for n in changed)
                if not outputs_only and not self._persist():
                    self._values = previous
                    return SetResult(False, current, f"not stored: {self.save_error}")
            listeners = list(self._listeners)
            result = SetResult(True, self._values[first], "", bool(changed))
        for name, value in changed.items():
            for listener in listeners:
                listener(name, value)
        return result

    # --- persistence ---------------------------------------------------------------------
    def _persist(self) -> bool:
        if self._store is None:
            return True
        try:
            self._store.save(RECORD_NAME, {"version": 1, "values": self._values})
        except StateStoreError as exc:
            self.save_error = str(exc)
            return False
        self.save_error = ""
        return True

    def _load(self) -> None:
        assert self._store is not None
        result = self._store.load(RECORD_NAME)
        if result.data is None:
            self.load_error = result.error
            return
        stored = result.data.get("values")
        if not isinstance(stored, dict):
            self.load_error = "stored parameters have no 'values' object; defaults used"
            return
        problems = []
        for name, value in stored.items():
            d = self._by_name.get(name)
            if d is None:
                problems.append(f"unknown {name!r} ignored")
                continue
            reason = self._check(d, value, allow_read_only=True)
            if reason:
                problems.append(reason)
                continue
            self._values[name] = d.coerce(value)
        for lo, hi in _ORDERED:
            if self._values[lo] > self._values[hi]:
                problems.append(f"stored {lo} > {hi}; both reset to defaults")
                for n in (lo, hi):
                    self._values[n] = self._by_name[n].coerce(self._by_name[n].default)
        self.load_error = "; ".join(problems)


def markdown_table(definitions: Iterable[ParamDef] = PARAMETERS) -> str:
    """The parameter reference as a Markdown table (docs derive from the definitions)."""
    rows = ["| name | type | default | min | max | unit | access | description |",
            "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for d in definitions:
        access = "read-only" if d.read_only else "read/write"
        rows.append(f"| {d.name} | {d.type.name} | {d.default:g} | {d.minimum:g} | "
                    f"{d.maximum:g} | {d.unit} | {access} | {d.description} |")
    return "\n".join(rows)


if __name__ == "__main__":
    print(markdown_table())
