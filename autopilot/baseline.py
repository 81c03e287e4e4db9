"""The model-based LQR-PI baseline (seed paper eqs. (17)-(20)): needs a design model.

The autopilot never imports the plant: the model comes as data, the JSON that
``python -m plant_sim linearize --json`` prints (a packaged copy for the eta =
5 deg trim is ``autopilot/data/design_model_eta5.json``; a test keeps it equal
to plant_sim's output). The autopilot reads its ``control_model``: the paper's
design model with the altitude kept (x_c = [V, alpha, h, theta, q, eta, eta_dot]),
because the learner's z = x_c' must be closed (``plant_sim.linearize``). For output
feedback (Algorithm 2) the baseline acts on z_bar through K_bar = K M_bar (Lemma 2) of
the paper's 6-state design model (its filters have no altitude), which needs the model
as well.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from autopilot.boundary import LEARNER_STATE_IDX
from autopilot.learning.algorithm2 import ParameterizationFilters, parameterization_matrices
from autopilot.learning.augmented import augment, lqr_pi
from autopilot.settings import A2_ORDER, FILTER_REALIZATION, N_STATES, ControlSettings

H_INDEX = LEARNER_STATE_IDX.index(2)
"""Position of h' in z (Algorithm 1)."""

PACKAGED_MODEL = "design_model_eta5.json"


@dataclass(frozen=True)
class LinearModel:
    """``x' = A x + B u_p``, ``y = C x`` (imperial; u_p = [delta_ao, delta_ec], y = V)."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray

    @property
    def n(self) -> int:
        return self.A.shape[0]


@dataclass(frozen=True)
class DesignModelData:
    """The packaged models at one trim: ``control`` (7 states, altitude kept: what
    Algorithm 1 learns on) and ``design`` (the paper's 6 states: Algorithm 2's filters).
    ``A``, ``B``, ``C`` are the control model's."""

    control: LinearModel
    design: LinearModel
    eta_deg: float

    @property
    def A(self) -> np.ndarray:
        return self.control.A

    @property
    def B(self) -> np.ndarray:
        return self.control.B

    @property
    def C(self) -> np.ndarray:
        return self.control.C

    def for_algorithm(self, algorithm: int) -> LinearModel:
        return self.control if algorithm == 1 else self.design


def _read_model(d: dict, key: str, n: int) -> LinearModel:
    if key not in d:
        raise KeyError(f"no {key!r}; regenerate the file with python -m plant_sim linearize "
                       "--json")
    A, B, C = (np.array(d[key][k], dtype=float) for k in ("A", "B", "C"))
    if A.shape != (n, n) or B.shape != (n, 2) or C.shape != (1, n):
        raise ValueError(f"{key} has shapes {A.shape}, {B.shape}, {C.shape}; expected "
                         f"({n}, {n}), ({n}, 2), (1, {n})")
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B)) and np.all(np.isfinite(C))):
        raise ValueError(f"{key} has non-finite entries")
    return LinearModel(A, B, C)


def load_design_model(path: str | Path | None = None) -> DesignModelData:
    """Read a design model JSON (``ValueError`` with a one-line reason if malformed)."""
    try:
        if path is None:
            text = resources.files("autopilot.data").joinpath(PACKAGED_MODEL).read_text()
        else:
            text = Path(path).read_text()
        d = json.loads(text)
        if not isinstance(d, dict):
            raise ValueError("top level is not an object")
        control = _read_model(d, "control_model", N_STATES)
        design = _read_model(d, "design_model", A2_ORDER)
        eta = float(d.get("eta_deg", float("nan")))
    except (OSError, KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"cannot read the design model {path or PACKAGED_MODEL}: {exc}") from None
    return DesignModelData(control, design, eta)


K0_R_FACTOR = 100.0
"""The model-based Algorithm 2 initial gain is the LQR-PI for (Q, 100 R): a gentle gain."""


def m_bar(model: DesignModelData, observer_pole: float = -5.0) -> np.ndarray:
    """M_bar of Lemma 2 (eq. (33)) for the autopilot's filters."""
    d = model.design
    filters = ParameterizationFilters(d.n, 2, 1, observer_pole, FILTER_REALIZATION)
    return parameterization_matrices(d.A, d.B, d.C, filters.Af, filters.b).M_bar


def baseline_gain(model: DesignModelData, q_diag, r_diag, algorithm: int = 1,
                  observer_pole: float = -5.0) -> np.ndarray:
    """K of the LQR-PI (Algorithm 1's z) or K M_bar (Algorithm 2's z_bar)."""
    lm = model.for_algorithm(algorithm)
    system = augment(lm.A, lm.B, lm.C)
    K, _ = lqr_pi(system, np.diag(design_q(q_diag, lm.n)), np.diag(r_diag))
    if algorithm == 1:
        return K
    return K @ m_bar(model, observer_pole)


def design_q(q_diag, n: int) -> tuple[float, ...]:
    """The weights for a model of ``n`` states: Algorithm 2's 6-state design model has no
    h, so its weights drop the h' entry of the 8 (``LQR_Q_H``)."""
    q = tuple(float(x) for x in q_diag)
    if n == N_STATES or len(q) != N_STATES + 1:
        return q
    return q[:H_INDEX] + q[H_INDEX + 1:]


FACTORY_Q_DIAG = (1.0, 1.0, 0.3, 1.0, 1.0, 1.0, 1.0, 1.0)
FACTORY_R_DIAG = (100.0, 100.0)
"""The factory gain's weights: the parameters' defaults, fixed here so that changing the
LQR_* parameters changes what is learned, not the gain a fresh vehicle flies."""


def factory_gain(model: DesignModelData) -> np.ndarray:
    """The factory gain: LQR-PI of ``model`` (the packaged eta = 5 deg control model) with
    :data:`FACTORY_Q_DIAG`, :data:`FACTORY_R_DIAG`.

    A design-time gain, as a manufacturer would ship one from a wind-tunnel model. On
    plant_sim's linearizations it stabilizes the closed loop from 0 to 18 deg of dihedral
    (lost at 18.2; open loop unstable from 11.3 deg); learning then improves on it wherever
    the aircraft is, without the model there.
    """
    return baseline_gain(model, FACTORY_Q_DIAG, FACTORY_R_DIAG, 1)


def with_model(settings: ControlSettings, model: DesignModelData) -> ControlSettings:
    """``settings`` with what the design model gives: the baseline and factory gains, output
    error's start model (Algorithm 1) and, for
    Algorithm 2, the paper's Q_bar = M_bar^T Q M_bar and K_bar0 = K_lqr(Q, 100 R) M_bar
    (used only when ``a2_model_cost`` / ``a2_model_k0`` ask for them)."""
    K = baseline_gain(model, settings.q_diag, settings.r_diag, settings.algorithm,
                      settings.observer_pole)
    if settings.algorithm == 1:
        c = model.control
        return dataclasses.replace(settings, baseline_K=K, factory_K=factory_gain(model),
                                   oe_model=(c.A, c.B, c.C))
    M = m_bar(model, settings.observer_pole)
    K0 = baseline_gain(model, settings.q_diag, K0_R_FACTOR * np.asarray(settings.r_diag),
                       2, settings.observer_pole)
    return dataclasses.replace(settings, baseline_K=K, m_bar=M, k0_model=K0)


def cost_gap(model: DesignModelData, K: np.ndarray, settings: ControlSettings) -> float:
    """Relative closed-loop cost gap ``(J(K) - J*) / J*`` of a gain of ``settings``'
    algorithm on ``model`` with the settings' weights (``inf`` when not stabilizing).

    Algorithm 1: ``K`` (2 x 8) on the control model against its LQR-PI. Algorithm 2:
    ``K_bar`` (2 x 19) with the autopilot's filters on the design model, against
    ``J* = trace(M_bar^T P M_bar)`` of the LQR-PI (the paper's comparison, Lemma 2).
    """
    from autopilot.learning.algorithm2 import filter_realization, output_feedback_cost
    from autopilot.learning.augmented import relative_cost_gap

    R = np.diag(settings.r_diag)
    if settings.algorithm == 1:
        c = model.control
        return relative_cost_gap(augment(c.A, c.B, c.C), K, np.diag(settings.q_diag), R)
    d = model.design
    Q = np.diag(settings.a2_q_diag())
    M = m_bar(model, settings.observer_pole)
    _, P = lqr_pi(augment(d.A, d.B, d.C), Q, R)
    j_star = float(np.trace(M.T @ P @ M))
    Af, b = filter_realization(d.n, settings.observer_pole, FILTER_REALIZATION)
    J = output_feedback_cost(d.A, d.B, d.C, Af, b, np.asarray(K, float), Q, R, M)
    return (J - j_star) / j_star
