"""Vibration signatures of a growing root crack on one pinion tooth of the chen2026-chord pair.

Crack depths 0 … 2 mm (angle 45°) on pinion tooth 0; at each depth a revolution-periodic response
at Ω = 0.9 (each depth starts from the last one's final state, as a crack grows on a test rig),
and its signatures (geardyn.analysis.signatures): the mesh stiffness's mean and minimum over the
revolution, the indicators of the DTE and of the pinion bearing's acceleration, and the
amplitudes of the sidebands z1 ± k around the mesh order. Prints the Markdown tables of
docs/damage.md and writes its figures. Run:
    python examples/damage_signatures.py [folder]      (default docs/figures)
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from geardyn.jobs import commands as jobs

from geardyn.figures import plots

from geardyn.analysis import signatures
from geardyn.config import load_config, preset_path
from geardyn.engine.options import DAMAGE_DEFAULTS

ROOT = Path(__file__).resolve().parents[1]
DEPTHS = np.linspace(0.0, 2e-3, 5)  # m
SIDEBANDS = 3  # the sideband orders z1 ± 1..3 tabulated
ROUND_OFF = 1e-9  # a line (or sideband ratio) below this share of the mesh line's is round-off


def fmt(x, spec: str = ".3f", floor: float = 0.0) -> str:
    """x as `spec`; "—" when undefined, "≈ 0" when below `floor` (round-off)."""
    return "—" if not np.isfinite(x) else "≈ 0" if abs(x) < floor else format(x, spec)


def study_of_crack():
    config = load_config(preset_path("chen2026-chord"))
    cases = jobs.damage_cases(jobs.system_of(config), "crack_depth", DEPTHS, tooth=0, gear="pinion")
    return signatures.severity_study(
        cases,
        DAMAGE_DEFAULTS["omega"],
        severity={"long_name": "crack depth", "units": "m"},
        transient=DAMAGE_DEFAULTS["transient"],
        revolutions=DAMAGE_DEFAULTS["revolutions"],
        samples_per_period=DAMAGE_DEFAULTS["samples"],
        rtol=1e-8,
    )


def indicator_table(study) -> str:
    k0 = float(study.mean_mesh_stiffness[0])
    lines = [
        "| crack depth (mm) | mean k_m (N/m) | change | min k_m (N/m) | motion | DTE RMS (µm) | kurtosis "
        "| crest factor | FM0 | FM4 | NA4 | sideband ratio DTE | sideband ratio ÿ1 |",
        "|---" * 13 + "|",
    ]
    for i, q in enumerate(study.severity.values):
        c = study.isel(severity=i)
        k = float(c.mean_mesh_stiffness)
        lines.append(
            f"| {q * 1e3:.1f} | {k:.5e} | {100 * (k / k0 - 1):+.3f} % | {float(c.min_mesh_stiffness):.5e} "
            f"| {c.motion.item()} | {float(c.dte_rms) * 1e6:.5f} | {fmt(float(c.dte_kurtosis))} "
            f"| {fmt(float(c.dte_crest_factor))} | {fmt(float(c.dte_fm0))} | {fmt(float(c.dte_fm4))} "
            f"| {fmt(float(c.dte_na4))} | {fmt(float(c.dte_sideband_ratio), '.3e', ROUND_OFF**2)} "
            f"| {fmt(float(c.acceleration_pinion_sideband_ratio), '.3e', ROUND_OFF**2)} |"
        )
    return "\n".join(lines)


def sideband_table(study) -> str:
    """Amplitudes of the DTE at the mesh order z1 and its sidebands z1 ± k, per depth."""
    z = int(study.attrs["mesh_order"])
    orders = [z + k for k in range(-SIDEBANDS, SIDEBANDS + 1)]
    head = " | ".join(f"{o}" for o in orders)
    lines = [f"| crack depth (mm) | {head} |", "|---" * (len(orders) + 1) + "|"]
    for i, q in enumerate(study.severity.values):
        amp = study.dte_spectrum.isel(severity=i).sel(order=orders).values * 1e9
        floor = ROUND_OFF * amp[SIDEBANDS]
        lines.append(f"| {q * 1e3:.1f} | " + " | ".join(fmt(a, ".4g", floor) for a in amp) + " |")
    return "\n".join(lines)


def main(folder: Path) -> None:
    study = study_of_crack()
    print(indicator_table(study), end="\n\n")
    print("DTE amplitudes (nm) at the pinion shaft orders around the mesh order:\n")
    print(sideband_table(study))
    plots.save(plots.plot_damage_indicators(study), folder / "damage_indicators.png")
    plots.save(plots.plot_damage_spectra(study), folder / "damage_spectra.png")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "docs" / "figures")
