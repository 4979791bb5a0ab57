"""The figures of a gear train: its interference (Campbell) diagram."""

from __future__ import annotations

import numpy as np

from geardyn.figures.style import figure


def plot_campbell(
    name: str, frequencies, lines: dict[str, float], crossings: list[dict], rpm_max: float, harmonics: int
):
    """Natural frequencies [Hz] against the input speed [rpm] (horizontal lines: the linear
    model's are constant), with harmonic h of every mesh's frequency (`lines`: mesh → mesh
    frequency per input rpm, in Hz per rpm) and their crossings marked."""
    fig, ax = figure(6.4, 4.2)
    rpm = np.array([0.0, rpm_max])
    top = 1.15 * max([max(frequencies)] + [harmonics * k * rpm_max for k in lines.values()])
    for f in frequencies:
        if f > 0:
            ax.axhline(f, color="0.35", lw=0.9, ls="--")
    styles = ["-", "-.", ":"]
    for j, (mesh, per_rpm) in enumerate(lines.items()):
        for h in range(1, harmonics + 1):
            ax.plot(
                rpm,
                h * per_rpm * rpm,
                color=f"C{j}",
                ls=styles[(h - 1) % len(styles)],
                label=f"{mesh}: {h}× mesh frequency",
            )
    if crossings:
        ax.plot(
            [c["input_rpm"] for c in crossings],
            [c["frequency_Hz"] for c in crossings],
            "o",
            mfc="none",
            color="k",
            ms=5,
            label="crossing",
        )
    ax.plot([], [], color="0.35", lw=0.9, ls="--", label="natural frequency (linearised, in contact)")
    ax.set(
        xlim=(0, rpm_max),
        ylim=(0, min(top, 1.3 * max(frequencies) if max(frequencies) > 0 else top)),
        xlabel="input speed [rpm]",
        ylabel="frequency [Hz]",
        title=f"Interference diagram: {name}",
    )
    ax.legend(loc="upper left", fontsize=7.5, ncols=2)
    return fig
