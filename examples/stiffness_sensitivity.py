"""How the mean TVMS of the paper's pair depends on what the paper does not print, on the
chen2026-chord preset's variant (the chord θ_f: the numbers of docs/stiffness.md's first table).

Prints Markdown tables: a0 against the bore radii, against E and ν, and the fitted w of the
free-frequency Fourier fit against the length of the fitted window. Run:
    python examples/stiffness_sensitivity.py
"""

import warnings

import geardyn as gd

ISO_MEAN, PAPER_A0 = 5.14e8, 5.5139e8
PRESET_VARIANT = gd.GearBearingSystem.from_preset("chen2026-chord").tvms_variant  # its θ_f: the chord angle


def mean(**overrides):
    pair = gd.GearPair.from_preset("chen2026-chord", **overrides)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # fillet fit range warnings: reported in the table
        return gd.mesh_stiffness(pair, mu=0.1, variant=PRESET_VARIANT).mean, pair


def row(label, a0):
    vs_iso, vs_paper = 100 * (a0 / ISO_MEAN - 1), 100 * (a0 / PAPER_A0 - 1)
    return f"| {label} | {a0 / 1e8:.4f} | {vs_iso:+.1f} % | {vs_paper:+.1f} % |"


print("| bores r_int (pinion, gear) [mm] | h_f (pinion, gear) | a0 [1e8 N/m] | vs ISO c_γα·L | vs paper a0 |")
print("|---|---|---|---|---|")
for b1, b2 in [(6, 12), (8, 16), (10, 20), (11, 30), (11.5, 35), (12, 40)]:
    a0, pair = mean(pinion={"z": 19, "bore_radius": b1 / 1e3}, gear={"z": 48, "bore_radius": b2 / 1e3})
    hf = [pair.tooth(g).root_radius / pair.tooth(g).bore_radius for g in ("pinion", "gear")]
    print(f"| {b1:g}, {b2:g} | {hf[0]:.2f}, {hf[1]:.2f} " + row("", a0)[3:])

print("\n| E [GPa], ν | a0 [1e8 N/m] | vs ISO c_γα·L | vs paper a0 |")
print("|---|---|---|---|")
for e, nu in [(200, 0.3), (206, 0.3), (210, 0.3), (206, 0.28), (206, 0.32)]:
    a0, _ = mean(youngs_modulus=e * 1e9, poisson_ratio=nu)
    print(row(f"{e}, {nu}", a0))

k = gd.mesh_stiffness(gd.GearPair.from_preset("chen2026-chord"), mu=0.1, variant=PRESET_VARIANT)
print("\n| fit window [mesh periods] | fitted w | error vs z1 = 19 |")
print("|---|---|---|")
for n in (1, 2, 3, 4, 4.5, 5, 10):
    f = gd.fourier_fit(k, order=8, free_frequency=True, window_periods=n)
    print(f"| {n:g} | {f.w:.5f} | {100 * f.w_relative_error:+.4f} % |")
