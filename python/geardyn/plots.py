"""Figures a researcher can put in a paper: labelled axes with units, legends, readable fonts.

Each function takes result objects (or datasets) and returns a matplotlib Figure; `save`
writes it as PNG at 200 dpi. Nothing here computes physics.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

STYLE = {
    "font.size": 10,
    "axes.labelsize": 10,
    "axes.titlesize": 10,
    "legend.fontsize": 8.5,
    "xtick.labelsize": 9,
    "ytick.labelsize": 9,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "lines.linewidth": 1.3,
    "figure.dpi": 100,
    "savefig.bbox": "tight",
}
GIGA = 1e8  # stiffness axis unit: 10^8 N/m


def figure(width: float = 6.4, height: float = 3.6, **kw):
    with plt.rc_context(STYLE):
        return plt.subplots(figsize=(width, height), layout="constrained", **kw)


def save(fig, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with plt.rc_context(STYLE):
        fig.savefig(path, dpi=200)
    plt.close(fig)
    return path


def legend_below(ax, ncols: int = 3, **kw) -> None:
    """Legend under the axes: never covers data."""
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), ncols=ncols, frameon=False, **kw)


def _angle_deg(theta) -> np.ndarray:
    return np.degrees(theta)


def _mark_breakpoints(ax, k, periods: float) -> None:
    """Thin vertical lines at the pitch crossings, labelled once."""
    labelled = False
    for i in range(math.ceil(periods)):
        for b in k.breakpoints:
            if b.kind != "pitch_crossing":
                continue
            t = b.angle + i * k.mesh_period
            if t <= periods * k.mesh_period:
                ax.axvline(
                    _angle_deg(t), color="0.5", lw=0.7, ls=":", label=None if labelled else "pitch point"
                )
                labelled = True


def plot_tvms_mu(stiffnesses: dict, periods: float = 2.0):
    """The paper's Fig. 4: k_m over `periods` mesh periods for several μ (pitch-point step visible)."""
    fig, ax = figure()
    for mu, k in sorted(stiffnesses.items()):
        theta = k.angles(periods, 3000)
        ax.plot(_angle_deg(theta), k(theta) / GIGA, label=f"μ = {mu:g}")
    _mark_breakpoints(ax, next(iter(stiffnesses.values())), periods)
    ax.set_xlabel("pinion angle θ (deg)")
    ax.set_ylabel("mesh stiffness $k_m$ ($10^8$ N/m)")
    ax.set_title("TVMS with sliding friction (DTVMS)")
    legend_below(ax, ncols=5)
    return fig


def plot_dtvms_vs_fttvms(k, fits: dict, periods: float = 2.0):
    """The paper's Fig. 5: exact DTVMS against Fourier series (label → FourierFit)."""
    fig, ax = figure()
    theta = k.angles(periods, 3000)
    ax.plot(_angle_deg(theta), k(theta) / GIGA, color="k", label=f"DTVMS (μ = {k.mu:g})")
    styles = ["--", "-.", ":"]
    for (label, fit), ls in zip(fits.items(), styles):
        ax.plot(_angle_deg(theta), fit(theta) / GIGA, ls=ls, label=label)
    _mark_breakpoints(ax, k, periods)
    ax.set_xlabel("pinion angle θ (deg)")
    ax.set_ylabel("mesh stiffness ($10^8$ N/m)")
    ax.set_title("DTVMS vs Fourier-series TVMS (FTTVMS)")
    legend_below(ax, ncols=2)
    return fig


def plot_components(k):
    """Stiffness components of one tooth pair along the path of contact (log scale)."""
    pair = k.pair
    from geardyn.stiffness.mesh import pair_compliances

    q = np.linspace(0.0, pair.contact_ratio, 1200, endpoint=False)

    comp = pair_compliances(pair, k.mu, q)
    rho = (pair.contact_start + q * pair.base_pitch) * 1e3
    fig, ax = figure(6.4, 4.0)
    colors = {"bending": "C0", "shear": "C1", "axial": "C2", "fillet": "C3"}
    for key, c in comp.items():
        if key == "hertz":
            ax.plot(rho, 1 / c / GIGA, color="C4", label="Hertzian $k_h$")
            continue
        gear, part = key
        ax.plot(
            rho,
            1 / c / GIGA,
            color=colors[part],
            ls="-" if gear == "pinion" else "--",
            label=f"{part}, {gear}",
        )
    total = 1 / sum(comp.values())
    ax.plot(rho, total / GIGA, color="k", lw=2, label="pair $k_j$")
    ax.axvline(pair.pitch_point * 1e3, color="0.5", lw=0.8, ls=":", label="pitch point")
    ax.set_yscale("log")
    ax.set_xlabel("contact position on the line of action $\\rho_1$ (mm)")
    ax.set_ylabel("stiffness ($10^8$ N/m)")
    ax.set_title(f"Stiffness components of one pair (μ = {k.mu:g}); solid: pinion, dashed: gear")
    legend_below(ax, ncols=3, fontsize=7.5)
    return fig
