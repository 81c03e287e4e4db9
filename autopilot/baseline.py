"""The model-based LQR-PI baseline (seed paper eqs. (17)-(20)): needs a design model.

The autopilot never imports the plant: the model comes as data, the JSON that
``python -m plant_sim linearize --json`` prints (a packaged copy for the eta =
5 deg trim is ``autopilot/data/design_model_eta5.json``; a test keeps it equal
to plant_sim's output). For output feedback (Algorithm 2) the baseline acts on
z_bar through K_bar = K M_bar (Lemma 2), which needs the model as well.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from autopilot.core import FILTER_REALIZATION, ControlSettings
from autopilot.learning.algorithm2 import ParameterizationFilters, parameterization_matrices
from autopilot.learning.augmented import augment, lqr_pi

PACKAGED_MODEL = "design_model_eta5.json"


@dataclass(frozen=True)
class DesignModelData:
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    eta_deg: float


def load_design_model(path: str | Path | None = None) -> DesignModelData:
    """Read a design model JSON (``ValueError`` with a one-line reason if malformed)."""
    try:
        if path is None:
            text = resources.files("autopilot.data").joinpath(PACKAGED_MODEL).read_text()
        else:
            text = Path(path).read_text()
        d = json.loads(text)
        dm = d["design_model"]
        A, B, C = (np.array(dm[k], dtype=float) for k in ("A", "B", "C"))
    except (OSError, KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"cannot read the design model {path or PACKAGED_MODEL}: {exc}") from None
    if A.shape != (6, 6) or B.shape != (6, 2) or C.shape != (1, 6):
        raise ValueError(f"design model has shapes {A.shape}, {B.shape}, {C.shape}; "
                         "expected (6, 6), (6, 2), (1, 6)")
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B)) and np.all(np.isfinite(C))):
        raise ValueError("design model has non-finite entries")
    return DesignModelData(A, B, C, float(d.get("eta_deg", float("nan"))))


K0_R_FACTOR = 100.0
"""The model-based Algorithm 2 initial gain is the LQR-PI for (Q, 100 R): a gentle gain."""


def m_bar(model: DesignModelData, observer_pole: float = -5.0) -> np.ndarray:
    """M_bar of Lemma 2 (eq. (33)) for the autopilot's filters."""
    filters = ParameterizationFilters(6, 2, 1, observer_pole, FILTER_REALIZATION)
    return parameterization_matrices(model.A, model.B, model.C, filters.Af, filters.b).M_bar


def baseline_gain(model: DesignModelData, q_diag, r_diag, algorithm: int = 1,
                  observer_pole: float = -5.0) -> np.ndarray:
    """K of the LQR-PI (Algorithm 1's z) or K M_bar (Algorithm 2's z_bar)."""
    system = augment(model.A, model.B, model.C)
    K, _ = lqr_pi(system, np.diag(q_diag), np.diag(r_diag))
    if algorithm == 1:
        return K
    return K @ m_bar(model, observer_pole)


def with_model(settings: ControlSettings, model: DesignModelData) -> ControlSettings:
    """``settings`` with what the design model gives: the baseline gain and, for
    Algorithm 2, the paper's Q_bar = M_bar^T Q M_bar and K_bar0 = K_lqr(Q, 100 R) M_bar
    (used only when ``a2_model_cost`` / ``a2_model_k0`` ask for them)."""
    K = baseline_gain(model, settings.q_diag, settings.r_diag, settings.algorithm,
                      settings.observer_pole)
    if settings.algorithm == 1:
        return dataclasses.replace(settings, baseline_K=K)
    M = m_bar(model, settings.observer_pole)
    K0 = baseline_gain(model, settings.q_diag, K0_R_FACTOR * np.asarray(settings.r_diag),
                       2, settings.observer_pole)
    return dataclasses.replace(settings, baseline_K=K, m_bar=M, k0_model=K0)
