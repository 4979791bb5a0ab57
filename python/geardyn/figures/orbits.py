"""Figures of periodic orbits and their continuation: Floquet multipliers against the unit
circle, continued branches over a bifurcation diagram."""

from __future__ import annotations

import itertools

import numpy as np

from geardyn.figures.style import MICRO, figure, legend_below, title


def plot_multipliers(multipliers: dict, attrs: dict | None = None):
    """Floquet multipliers in the complex plane with the unit circle (label → array); the title
    names what they were computed from (`subject` of `attrs`)."""
    fig, ax = figure(4.4, 4.2)
    t = np.linspace(0, 2 * np.pi, 400)
    ax.plot(np.cos(t), np.sin(t), color="0.5", lw=0.8, label="unit circle")
    for (label, mu), m in zip(multipliers.items(), ["o", "s", "^", "D", "v"]):
        mu = np.asarray(mu)
        ax.plot(mu.real, mu.imag, m, ls="none", ms=5, mfc="none", label=label)
    ax.set_aspect("equal")
    ax.set_xlabel("Re μ")
    ax.set_ylabel("Im μ")
    ax.set_title(title("Floquet multipliers", attrs or {}))
    legend_below(ax, ncols=2)
    return fig


def plot_branches(branches, bifurcation_ds=None, direction: str = "up", attrs: dict | None = None):
    """Continuation branches (δ at each orbit's stroboscopic points vs Ω, as the brute-force
    points beneath; stable solid, unstable dashed; bifurcation points marked) over the
    brute-force diagram, and below it the largest Lyapunov exponent: from the sweep and
    ln|μ_max|/n per mesh period along the branches, whole (unstable parts dashed). The title names what
    they were computed from (`subject`): `attrs`, else the brute-force diagram's."""
    fig, (ax, ax2) = figure(6.8, 5.8, nrows=2, sharex=True, gridspec_kw={"height_ratios": [3, 1.3]})
    if bifurcation_ds is not None:
        sub = bifurcation_ds.sel(direction=direction)
        x = sub.omega.values
        y = sub.section_delta.values * MICRO
        ax.scatter(
            np.broadcast_to(x[:, None], y.shape).ravel(),
            y.ravel(),
            s=0.5,
            color="0.6",
            lw=0,
            label="brute force (stroboscopic δ)",
        )
        lam = sub.lyapunov.values
        ax2.plot(x, lam, ".", ms=2.5, color="0.4", label="brute-force sweep (where computed)")
    markers = {
        "period_doubling": ("v", "tab:red"),
        "fold": ("s", "tab:green"),
        "neimark_sacker": ("D", "tab:purple"),
        "grazing": ("x", "k"),
    }
    labelled = set()
    for k, br in enumerate(branches):
        om = np.asarray(br.omega)
        if om.size == 0:
            continue
        # δ at the orbit's n section points: the quantity of the brute-force points beneath
        sd = np.asarray(br.section_delta).reshape(om.size, -1) * br.length_scale * MICRO
        stable = np.asarray(br.stable)
        color = f"C{k % 10}"
        for (part, ls), j in itertools.product(((stable, "-"), (~stable, "--")), range(sd.shape[1])):
            what = "stable" if ls == "-" else "unstable"
            label = f"P-{br.period} orbit, {what}" if j == 0 and part.any() else None
            ax.plot(om, np.where(part, sd[:, j], np.nan), ls=ls, color=color, lw=1.3, label=label)
        lam = np.log(np.max(np.abs(np.asarray(br.multipliers)), axis=1)) / (br.period * br.revolution_period)
        for part, ls in ((stable, "-"), (~stable, "--")):
            label = f"P-{br.period}: ln|μ₁|/n" + (", unstable" if ls == "--" else "")
            ax2.plot(
                om,
                np.where(part, lam, np.nan),
                ls=ls,
                color=color,
                lw=1.0,
                label=label if part.any() else None,
            )
        for p in br.points:
            m, c = markers[p.kind]
            i = int(np.argmin(np.abs(om - p.omega)))
            ax.plot(
                np.full(sd.shape[1], p.omega),
                sd[i],
                m,
                color=c,
                ms=7,
                mfc="none",
                mew=1.4,
                label=p.kind.replace("_", " ") if p.kind not in labelled else None,
            )
            labelled.add(p.kind)
    ax.set_ylabel("stroboscopic δ (µm)")
    over = " over the brute-force diagram" if bifurcation_ds is not None else ""
    ax.set_title(
        title(f"Continuation of periodic orbits{over}", attrs or getattr(bifurcation_ds, "attrs", {}))
    )
    ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), frameon=False, fontsize=8, markerscale=1.2)
    ax2.axhline(0, color="0.5", lw=0.6)
    ax2.set_ylabel("λ₁ (1/mesh period)")
    ax2.set_xlabel("dimensionless mesh frequency Ω")
    ax2.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), frameon=False, fontsize=8, markerscale=2)
    return fig
