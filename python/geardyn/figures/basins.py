"""The figure of a basin map (`gd.plot_basins`): each initial state coloured by the attractor it
settles on, the attractors' own section points on top, a legend of their classes, basin shares,
disengagement ratios and DTE."""

from __future__ import annotations

import numpy as np

from geardyn.analysis.basins import FAILED, NOT_SETTLED
from geardyn.figures.maps import cell_edges

MICRO = 1e6  # m → µm (matplotlib, with figures.style, is imported when a figure is drawn)

#: Colours of the attractors in the order found (a qualitative palette), of the points that did
#: not settle and of failed ones.
PALETTE = ("#4c72b0", "#dd8452", "#55a868", "#c44e52", "#8172b3", "#937860", "#da8bc3", "#8c8c8c", "#ccb974")
NOT_SETTLED_COLOR, FAILED_COLOR = "#d9d9d9", "#000000"


def attractor_label(ds, i: int) -> str:
    """A legend entry: class, share of the plane, disengagement ratio and RMS DTE."""
    ratio = float(ds.attractor_disengagement_ratio.values[i])
    rms = float(ds.attractor_dte_rms.values[i]) * MICRO
    share = float(ds.attractor_basin_fraction.values[i])
    settled = "" if int(ds.attractor_settled.values[i]) == 1 else ", not settled"
    return (
        f"A{i}: {ds.attractor_motion.values[i]}{settled}, basin {100 * share:.1f} %, "
        f"disengagement {100 * ratio:.1f} %, DTE RMS {rms:.3g} µm"
    )


def plot_basins(ds):
    """Basins of attraction of a `gd.basins` dataset over its plane (first coordinate on x)."""
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    from geardyn.figures.style import figure, title

    x, y = ds.attrs["plane"].split(",")
    k = ds.sizes["attractor"]
    colors = [FAILED_COLOR, NOT_SETTLED_COLOR] + [PALETTE[i % len(PALETTE)] for i in range(k)]
    cmap = ListedColormap(colors)
    norm = BoundaryNorm(np.arange(FAILED - 0.5, k + 0.5), cmap.N)
    fig, ax = figure(6.4, 5.2)
    xe = cell_edges(ds[x].values, (-np.inf, np.inf))
    ye = cell_edges(ds[y].values, (-np.inf, np.inf))
    ax.pcolormesh(xe, ye, ds.attractor.transpose(y, x).values, cmap=cmap, norm=norm, rasterized=True)
    handles = []
    for i in range(k):
        handles.append(Patch(color=colors[i + 2], label=attractor_label(ds, i)))
        if {x, y} == {"delta", "delta_dot"}:  # the attractor's own stroboscopic points
            scale = float(ds.attrs.get("scale_length_m", np.nan))
            d, v = _section_in_plane(ds, i, scale)
            pts = (d, v) if x == "delta" else (v, d)
            ax.plot(*pts, "o", ms=4.5, mfc=colors[i + 2], mec="black", mew=0.9)
    if handles and {x, y} == {"delta", "delta_dot"}:
        dots = dict(marker="o", ls="", mfc="white", mec="black", mew=0.9)
        handles.append(Line2D([], [], **dots, label="each attractor's stroboscopic points (its own run)"))
    for code, color, what in (
        (NOT_SETTLED, NOT_SETTLED_COLOR, "not settled"),
        (FAILED, FAILED_COLOR, "failed"),
    ):
        n = int((ds.attractor == code).sum())
        if n:
            handles.append(Patch(color=color, label=f"{what}: {100 * n / ds.attractor.size:.1f} %"))
    ax.set_xlabel(ds[x].attrs.get("long_name", x))
    ax.set_ylabel(ds[y].attrs.get("long_name", y))
    ax.set_xlim(xe[0], xe[-1])
    ax.set_ylim(ye[0], ye[-1])
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncols=1, frameon=False)
    n_x, n_y = ds.sizes[x], ds.sizes[y]
    head = f"Basins of attraction at Ω = {float(ds.attrs['omega']):g} ({n_x} × {n_y} initial states at t = 0)"
    ax.set_title(title(head, ds.attrs))
    return fig


def _section_in_plane(ds, i: int, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """An attractor's stroboscopic points in the plane's dimensionless δ, δ′ (its own run)."""
    d = ds.attractor_section_delta.values[i]
    v = ds.attractor_section_delta_dot.values[i]
    wn = float(ds.attrs["natural_frequency_rad_s"])
    return d / scale, v / (scale * wn)
