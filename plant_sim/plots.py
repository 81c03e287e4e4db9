"""Figures of the sweep: trim inputs against dihedral (seed paper Fig. 3) and
poles against dihedral (Fig. 4: all poles, and the dominant ones)."""

from __future__ import annotations

import math

import numpy as np

from plant_sim.sweep import SweepResult


def plot_sweep(result: SweepResult, path: str) -> None:
    """Write a PNG with the trim inputs (left) and pole maps (middle, right)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    etas = np.degrees([p.eta_rad for p in result.points])
    u = np.array([p.model.u_trim for p in result.points])
    poles = [p.model.poles() for p in result.points]
    fig, axes = plt.subplots(1, 3, figsize=(17, 5), layout="constrained")
    ax = axes[0]
    ax.plot(etas, u[:, 0] / 10.0, label="thrust T / 10 (lbf)")
    for i, name in ((2, "delta_ao"), (3, "delta_ec"), (4, "delta_eo")):
        ax.plot(etas, np.degrees(u[:, i]), label=f"{name} (deg)")
    ax.set_xlabel("dihedral eta (deg)")
    ax.set_title("Trim inputs (seed paper Fig. 3)")
    ax.grid(True)
    ax.legend()
    cmap = plt.get_cmap("viridis")
    for ax, title, dominant in ((axes[1], "Poles of A_p (Fig. 4a)", False),
                                (axes[2], "Dominant poles (Fig. 4b)", True)):
        for eta, p in zip(etas, poles, strict=True):
            sel = p[np.abs(p) < 1.5] if dominant else p
            ax.scatter(sel.real, sel.imag, color=cmap(eta / max(etas.max(), 1e-9)), s=12)
        ax.axvline(0.0, color="k", lw=0.8)
        ax.set_xlabel("real (1/s)")
        ax.set_ylabel("imaginary (rad/s)")
        ax.set_title(title)
        ax.grid(True)
    if result.first_unstable_eta_rad is not None:
        axes[2].set_title(f"Dominant poles; unstable from "
                          f"{math.degrees(result.first_unstable_eta_rad):.3f} deg")
    sm = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(etas.min(), etas.max()))
    fig.colorbar(sm, ax=axes[1:], label="eta (deg)")
    fig.savefig(path, dpi=110)
    plt.close(fig)
