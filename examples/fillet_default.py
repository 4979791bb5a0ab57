"""The fillet-foundation angle θ_f and height u_f against independent figures (docs/stiffness.md,
"The fillet-foundation angle and height: evidence for the default").

Three standard pairs (α0 = 20°, x = 0, h_a* = 1, h_f* = 1.25, steel): the paper's (chen2026, at its
μ = 0.1, against its Table 2 a0), the ks1991 preset's 25/25 (m = 3 mm) and a 30/60 (m = 3 mm,
b = 30 mm, bores 20 and 35 mm), both at μ = 0. Each is set against ISO 6336-1 Method B
(`geardyn.model.iso6336`, solid blanks, at a unit load of at least 100 N/mm, where the standard
applies no load reduction, as a potential-energy model has none): c'·b, the largest single-pair
stiffness, and c_γα·b, the mean mesh stiffness; both include the standard's C_M = 0.8 (its
theoretical values are 1.25 times these). Columns: θ_f of pinion and gear, the mean k̄, the mean
over the double- and the single-contact stretches of a mesh period, the largest single-pair
stiffness (the stiffness of one pair anywhere on its path; it is the upper bound of the
single-contact level) and k̄ against ISO's c_γα·b and, for chen2026, against Table 2's a0.
Then: the mean in each convention of u_f; k̄ against c_γα·b over a series of pairs (m = 3 mm,
b = 30 mm, μ = 0) with both bores at one ratio h_f = Rf / r_int; and the ks1991 pair's k̄ against
the bore ratio, with the fillet foundation's share of the pair's compliance at the pitch point.
Prints Markdown tables. Run:
    python examples/fillet_default.py
"""

import math
import warnings

import numpy as np

import geardyn as gd
from geardyn.io.paper import paper_fourier_coefficients, paper_mu
from geardyn.model import iso6336
from geardyn.model.stiffness.fillet import FilletFitRangeWarning, fillet_angle
from geardyn.model.stiffness.mesh import pair_compliances

ISO_FULL_LOAD = 100.0  # N/mm: from here on c' has no load factor
TIP_RADII = (0.25, 0.30, 0.38)  # ρ* of the generating rack; 0.38: ISO 53 profile A
HEIGHTS = ("chord", "root_circle", "base_circle", "contact_point")
NODES, WEIGHTS = np.polynomial.legendre.leggauss(64)

RACK = {"fillet_angle": "rack_generated"}  # ρ* = 0.38 (the default)
CHORD = {"fillet_angle": "chord"}
SERIES = ((19, 38), (25, 50), (30, 60), (40, 80), (50, 100), (30, 30), (60, 60))


def standard_pair(z1: int, z2: int, bores: tuple[float, float], module=0.003, width=0.030) -> gd.GearPair:
    return gd.GearPair(
        pinion={"z": z1, "profile_shift": 0.0, "bore_radius": bores[0]},
        gear={"z": z2, "profile_shift": 0.0, "bore_radius": bores[1]},
        module=module,
        pressure_angle=math.radians(20.0),
        face_width=width,
    )


def at_bore_ratio(z1: int, z2: int, h_f: float, module=0.003, width=0.030) -> gd.GearPair:
    """Both bores at r_int = Rf / h_f (Rf = m z / 2 − 1.25 m)."""
    bores = tuple((module * z / 2 - 1.25 * module) / h_f for z in (z1, z2))
    return standard_pair(z1, z2, bores, module, width)


PAIRS = {
    "chen2026 19/48, m 2": (gd.GearPair.from_preset("chen2026"), paper_mu()),
    "ks1991 25/25, m 3": (gd.GearPair.from_preset("ks1991"), 0.0),
    "30/60, m 3": (standard_pair(30, 60, (0.020, 0.035)), 0.0),
}
PAPER_A0 = paper_fourier_coefficients()["a"][0]


def stiffness(pair, mu, **variant):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FilletFitRangeWarning)  # θ_f beyond 0.12: said in the text
        return gd.mesh_stiffness(pair, mu, variant)


def mean_over(k, lo: float, hi: float) -> float:
    """The mean of k_m over the mesh phases [lo, hi), split at its breakpoints (Gauss–Legendre)."""
    cuts = sorted({lo, hi, *(b.phase for b in k.breakpoints if lo < b.phase < hi)})
    total = 0.0
    for a, b in zip(cuts[:-1], cuts[1:], strict=True):
        u = 0.5 * (a + b) + 0.5 * (b - a) * NODES
        total += 0.5 * (b - a) * float(WEIGHTS @ k(u * k.mesh_period))
    return total / (hi - lo)


def levels(k, pair) -> tuple[float, float, float]:
    """Means over the double-contact [0, ε − 1) and single-contact [ε − 1, 1) stretches, and
    the largest single-pair stiffness (sampled at 4001 points along the path)."""
    double, single = mean_over(k, 0.0, pair.contact_ratio - 1.0), mean_over(k, pair.contact_ratio - 1.0, 1.0)
    q = np.linspace(0.0, pair.contact_ratio, 4001, endpoint=False)
    return double, single, float(np.max(k.pair_stiffness(q)))


def iso(pair) -> tuple[float, float]:
    """ISO 6336-1 c'·b and c_γα·b [N/m]."""
    width_mm = pair.face_width * 1e3
    c1 = iso6336.single_stiffness(pair, ISO_FULL_LOAD) * width_mm * 1e6
    return c1, iso6336.mesh_stiffness(pair, ISO_FULL_LOAD) * width_mm * 1e6


def pct(value: float, ref: float) -> str:
    return f"{100 * (value / ref - 1):+.1f} %"


print(
    "| pair | θ_f | θ_f pinion, gear [rad] | k̄ [1e8 N/m] | double [1e8] | single [1e8] "
    "| max pair [1e8] (vs ISO c'·b) | k̄ vs ISO c_γα·b | k̄ vs Table 2 a0 |"
)
print("|---|---|---|---|---|---|---|---|---|")
for label, (pair, mu) in PAIRS.items():
    c1, cg = iso(pair)
    print(
        f"| {label}, μ = {mu:g} | ISO 6336-1 | — | {cg / 1e8:.4f} | — | — | {c1 / 1e8:.4f} | — | "
        + (f"{pct(cg, PAPER_A0)} |" if label.startswith("chen2026") else "— |")
    )
    options = [("chord", CHORD)] + [
        (f"rack, ρ* = {r:.2f}", {"fillet_angle": "rack_generated", "rack_tip_radius": r}) for r in TIP_RADII
    ]
    for name, v in options:
        k = stiffness(pair, mu, **v)
        theta = [fillet_angle(pair, g, gd.TVMSVariant(**v)) for g in ("pinion", "gear")]
        double, single, top = levels(k, pair)
        paper = pct(k.mean, PAPER_A0) if label.startswith("chen2026") else "—"
        print(
            f"| {label}, μ = {mu:g} | {name} | {theta[0]:.4f}, {theta[1]:.4f} | {k.mean / 1e8:.4f} "
            f"| {double / 1e8:.4f} | {single / 1e8:.4f} | {top / 1e8:.4f} ({pct(top, c1)}) "
            f"| {pct(k.mean, cg)} | {paper} |"
        )

print("\n| pair | θ_f | " + " | ".join(f"u_f = {h}" for h in HEIGHTS) + " |")
print("|---|---|" + "---|" * len(HEIGHTS))
for label, (pair, mu) in PAIRS.items():
    _, cg = iso(pair)
    for name, v in (("chord", CHORD), ("rack, ρ* = 0.38", RACK)):
        means = [stiffness(pair, mu, **v, fillet_height=h).mean for h in HEIGHTS]
        print(f"| {label} | {name} | " + " | ".join(f"{m / 1e8:.4f} ({pct(m, cg)})" for m in means) + " |")

print(
    "\n| pair (m 3, b 30 mm, μ = 0) | h_f | θ_f pinion: chord, rack [rad] "
    "| chord vs ISO c_γα·b | rack vs ISO c_γα·b |"
)
print("|---|---|---|---|---|")
deviations = {"chord": [], "rack": []}
for h_f in (2.0, 2.5):
    for z1, z2 in SERIES:
        pair = at_bore_ratio(z1, z2, h_f)
        _, cg = iso(pair)
        chord, rack = (stiffness(pair, 0.0, **v).mean / cg - 1 for v in (CHORD, RACK))
        deviations["chord"].append(chord)
        deviations["rack"].append(rack)
        theta = [fillet_angle(pair, "pinion", gd.TVMSVariant(**v)) for v in (CHORD, RACK)]
        print(
            f"| {z1}/{z2} | {h_f:g} | {theta[0]:.4f}, {theta[1]:.4f} "
            f"| {100 * chord:+.1f} % | {100 * rack:+.1f} % |"
        )
for stat, f, sign in (("mean", np.mean, "+"), ("RMS", lambda d: np.sqrt(np.mean(np.square(d))), "")):
    cells = " | ".join(f"{100 * f(deviations[n]):{sign}.1f} %" for n in ("chord", "rack"))
    print(f"| all {len(deviations['chord'])}, {stat} | — | — | {cells} |")

print(
    "\n| ks1991 25/25, h_f = Rf / r_int | chord: k̄ vs ISO c_γα·b | fillet share at the pitch point | "
    "rack: k̄ vs ISO c_γα·b | fillet share at the pitch point |"
)
print("|---|---|---|---|---|")
for h_f in (1.5, 2.25, 3.0, 5.0, 7.0):
    pair = at_bore_ratio(25, 25, h_f, width=0.020)
    _, cg = iso(pair)
    cells = []
    for v in (CHORD, RACK):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FilletFitRangeWarning)
            parts = pair_compliances(pair, 0.0, np.array([pair.pitch_phase]), variant=gd.TVMSVariant(**v))
        share = sum(parts[(g, "fillet")][0] for g in ("pinion", "gear")) / sum(c[0] for c in parts.values())
        cells += [pct(stiffness(pair, 0.0, **v).mean, cg), f"{100 * share:.1f} %"]
    print(f"| {h_f:g} | " + " | ".join(cells) + " |")
