"""Mesh stiffness of the chen2026-chord pair with a root crack on pinion tooth 0, against its depth.

Prints the Markdown tables of docs/damage.md ("Stiffness of damaged teeth") and writes its
figure: the mesh stiffness around the mesh periods where the cracked tooth is in contact, and
the reductions against the crack depth. Run:
    python examples/damage_stiffness.py [output.png]      (default docs/figures/damage_stiffness.png)
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

import geardyn as gd
from geardyn.figures.plots import figure, legend_below, save
from geardyn.model.stiffness.damage import (
    Breakage,
    Crack,
    CrackSection,
    DamagedMesh,
    Spall,
    TipRelief,
    piece_integral,
)

ROOT = Path(__file__).resolve().parents[1]
ANGLE_DEG = 45.0
DEPTHS_MM = (0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0)
WINDOW = (-1.0, 3.0)  # mesh periods around pair 0's entry: the cracked tooth meets pairs 0 (and 19 ≡ 0)


def cracked(system: gd.GearBearingSystem, depth_mm: float) -> tuple[DamagedMesh, float]:
    """The DamagedMesh with a crack on pinion tooth 0, and the seconds it took to build."""
    crack = Crack(gear="pinion", tooth=0, depth=depth_mm * 1e-3, angle_deg=ANGLE_DEG)
    start = time.perf_counter()
    mesh = DamagedMesh(system.pair, system.mu, damages=[crack])
    return mesh, time.perf_counter() - start


def window_angles(mesh: DamagedMesh, points: int = 4000) -> np.ndarray:
    return np.linspace(*WINDOW, points) * mesh.mesh_period


def pair_mean(mesh: DamagedMesh, j: int = 0) -> float:
    """Mean stiffness of pair j over the path of contact, ∫ k_j dq / ε."""
    return sum(piece_integral(p) for p in mesh.pair_pieces(j)) / mesh.pair.contact_ratio


def largest_drop(mesh: DamagedMesh) -> float:
    """Largest relative drop of k_m against the healthy mesh at the same angle (right limits)."""
    theta = mesh.angles(points_per_period=4000)
    return float(np.max(1.0 - mesh(theta) / mesh.healthy(theta)))


def crack_table(system: gd.GearBearingSystem) -> list[tuple[float, DamagedMesh]]:
    rows = [(q, *cracked(system, q)) for q in DEPTHS_MM]
    healthy = rows[0][1]
    h0 = pair_mean(healthy)
    print(f"crack on pinion tooth 0 at υ = {ANGLE_DEG:g}°, μ = {system.mu:g} (R = 19 mesh periods)\n")
    print(
        "| depth q [mm] | h_q [mm] | mean k̄ [N/m] | Δk̄ | min k_m [N/m] | Δmin | cracked pair's mean "
        "[N/m] | Δ | largest drop of k_m |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    t = system.pair.tooth("pinion")
    for q, mesh, _ in rows:
        h_q = CrackSection.of(
            t, Crack(gear="pinion", tooth=0, depth=q * 1e-3, angle_deg=ANGLE_DEG), mesh.variant
        )
        pm = pair_mean(mesh)
        cells = [
            f"{q:g}",
            f"{h_q.end_half * 1e3:+.3f}",
            f"{mesh.mean:.4e}",
            f"{100 * (mesh.mean / healthy.mean - 1):+.2f} %",
            f"{mesh.min:.4e}",
            f"{100 * (mesh.min / healthy.min - 1):+.1f} %",
            f"{pm:.4e}",
            f"{100 * (pm / h0 - 1):+.1f} %",
            f"{100 * largest_drop(mesh):.1f} %",
        ]
        print("| " + " | ".join(cells) + " |")
    print("\nbuilt in " + ", ".join(f"{seconds * 1e3:.0f} ms (q = {q:g} mm)" for q, _, seconds in rows))
    return [(q, mesh) for q, mesh, _ in rows]


def other_damage_table(system: gd.GearBearingSystem) -> None:
    load = system.load_torque / system.pair.tooth("pinion").base_radius
    cases = {
        "spall on pinion tooth 0: 2 mm from 3 mm, 50 % of the width": Spall(
            gear="pinion", tooth=0, start=3e-3, length=2e-3, width_fraction=0.5
        ),
        "pinion tooth 0 broken, 0.5 mm off the tip": Breakage(gear="pinion", tooth=0, height=0.5e-3),
        f"linear tip relief on every pinion tooth, 10 µm over 1.5 mm, W = {load:.1f} N": TipRelief(
            gear="pinion", tooth="all", amount=10e-6, start=1.5e-3
        ),
        "the same relief, W = 3000 N": TipRelief(gear="pinion", tooth="all", amount=10e-6, start=1.5e-3),
    }
    print("\n| damage | R | mean k̄ [N/m] | Δk̄ | min k_m [N/m] | Δmin |")
    print("|---|---|---|---|---|---|")
    for label, damage in cases.items():
        mesh = DamagedMesh(system.pair, system.mu, damages=[damage], load=3000.0 if "3000" in label else load)
        h = mesh.healthy
        print(
            f"| {label} | {mesh.period} | {mesh.mean:.4e} | {100 * (mesh.mean / h.mean - 1):+.2f} % "
            f"| {mesh.min:.4e} | {100 * (mesh.min / h.min - 1):+.1f} % |"
        )


def plot(rows: list[tuple[float, DamagedMesh]], out: Path) -> Path:
    fig, (ax_k, ax_r) = figure(10.0, 4.2, ncols=2)
    healthy = rows[0][1]
    for q, mesh in rows:
        theta = window_angles(mesh)
        ax_k.plot(theta / mesh.mesh_period, mesh(theta) / 1e8, lw=1.0, label=f"q = {q:g} mm")
    ax_k.set(xlabel="mesh periods after the cracked tooth's pair enters", ylabel="k_m [1e8 N/m]")
    ax_k.set(title=f"crack on pinion tooth 0, υ = {ANGLE_DEG:g}°")
    legend_below(ax_k, ncols=4)
    depth = np.array([q for q, _ in rows])
    ax_r.plot(depth, [100 * (1 - m.min / healthy.min) for _, m in rows], "o-", label="min k_m")
    ax_r.plot(
        depth,
        [100 * (1 - pair_mean(m) / pair_mean(healthy)) for _, m in rows],
        "s-",
        label="cracked pair's mean",
    )
    ax_r.plot(
        depth, [100 * (1 - m.mean / healthy.mean) for _, m in rows], "^-", label="mean over a revolution"
    )
    t = healthy.pair.tooth("pinion")
    centre = 1e3 * t.base_half_thickness / math.sin(math.radians(ANGLE_DEG))  # h_q = 0
    ax_r.axvspan(centre, depth[-1], color="0.92", zorder=0)
    ax_r.text(centre, 68, " crack end beyond\n the centre line", va="top", fontsize=8)
    ax_r.set(xlabel="crack depth q [mm]", ylabel="reduction [%]", title="reduction against the healthy pair")
    legend_below(ax_r, ncols=2)
    return save(fig, out)


def main(out: Path) -> None:
    system = gd.GearBearingSystem.from_preset("chen2026-chord")
    rows = crack_table(system)
    other_damage_table(system)
    print(f"\nwrote {plot(rows, out)}")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "docs" / "figures" / "damage_stiffness.png")
