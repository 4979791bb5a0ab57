"""Continuation through a grazing (`continue_orbit(through_grazing=True)`, `geardyn continue
--through-grazing`) against the exact orbits of tests/grazing_reference.py: the torsional
constant-stiffness case of tests/test_grazing_scaling.py, whose P-1 orbit first touches the flank
at Ω_g = 0.754882579 and has one flight per period past it.

The multipliers are derived here from the reference's pieces alone. In s = δ − b (over b) the
tangent flow is e^{A t} on each piece, A_c = [[0, 1], [−1, −2ζ]] in contact and in flight
A_f = [[0, 1], [0, −2ζ]] ("always") or [[0, 1], [0, 0]] ("contact"); the section's (x, x′) differ
from (s, s′) by functions of τ only, so they have the same tangent flow. At an event on s = 0 the
saltation matrix is S = I + (f⁺ − f⁻)∇hᵀ/(∇h·f⁻) (docs/floquet.md) with ∇h = (1, 0): with
"contact" the field jumps by the damping force, S = [[1, 0], [2ζ, 1]] at the loss and
[[1, 0], [−2ζ, 1]] at the impact (whatever the speeds); with "always" S = I. One period from the
section (τ = 0, in contact): contact to the loss τ_l, the flight Δ, contact to T = 2π/Ω.
Before Ω_g, M = e^{A_c T}: |μ| = e^{−ζT} (also past it with "always": both pieces have the trace
−2ζ and S = I, docs/grazing.md).
"""

import json
import math
import subprocess
import sys
import tomllib
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import expm

import geardyn as gd
from geardyn.analysis import floquet
from geardyn.config import preset_path
from geardyn.io.datasets import read_netcdf

sys.path.insert(0, str(Path(__file__).parent))
from grazing_reference import Grazing  # noqa: E402
from test_grazing_scaling import LOAD, TE, ZETA, grazing_system  # noqa: E402

#: the continued range about Ω_g, and the arclength step
HALF_RANGE, STEP = 0.006, 3e-3


@cache
def true_orbit(g: Grazing, omega: float):
    """The reference's orbit past Ω_g (each a Newton solve on matrix exponentials: cached)."""
    return g.true_orbit(omega)


def exact_monodromy(g: Grazing, omega: float) -> np.ndarray:
    period = 2 * math.pi / omega
    contact = np.array([[0.0, 1.0], [-1.0, -2 * g.zeta]])
    if g.penetration(omega) <= 0:
        return expm(contact * period)
    orbit = true_orbit(g, omega)
    damped_flight = g.damping == "always"
    flight = np.array([[0.0, 1.0], [0.0, -2 * g.zeta if damped_flight else 0.0]])
    jump = 0.0 if damped_flight else 2 * g.zeta
    loss, impact = np.array([[1.0, 0.0], [jump, 1.0]]), np.array([[1.0, 0.0], [-jump, 1.0]])
    tau_l, dt = orbit.loss_time, orbit.flight
    return expm(contact * (period - tau_l - dt)) @ impact @ expm(flight * dt) @ loss @ expm(contact * tau_l)


def exact_section(g: Grazing, omega: float) -> np.ndarray:
    return true_orbit(g, omega).section if g.penetration(omega) > 0 else g.virtual_section(omega)


def assert_branch_is_the_exact_one(g: Grazing, omegas, states, multipliers, graze: dict):
    wg = g.grazing_omega()
    assert abs(graze["omega"] - wg) <= graze["omega_tolerance"] + 1e-9  # observed 5e-11, 2.6e-9
    past = [w > wg for w in omegas]
    assert sum(past) >= 3 and omegas[-1] == pytest.approx(wg + HALF_RANGE, abs=1e-9)
    for w, x, mu in zip(omegas, states, multipliers):
        np.testing.assert_allclose(x, exact_section(g, w), rtol=0, atol=1e-9, err_msg=f"Ω = {w}")
        want = np.linalg.eigvals(exact_monodromy(g, w))
        np.testing.assert_allclose(np.sort_complex(mu), np.sort_complex(want), rtol=0, atol=1e-8)
        if g.damping == "always" or w < wg:
            np.testing.assert_allclose(np.abs(mu), math.exp(-g.zeta * 2 * math.pi / w), rtol=1e-9)


def test_the_branch_continued_through_the_grazing_is_the_exact_one(damping="always"):
    """With "always" (S = I); "contact", with its saltation matrices, through the CLI below."""
    g, system = Grazing(TE, LOAD, ZETA, damping), grazing_system(damping)
    w0, wg = g.grazing_omega() - HALF_RANGE, g.grazing_omega()
    (branch,) = floquet.continue_orbit(
        system, (w0, wg + HALF_RANGE), 1, g.virtual_section(w0), step=STEP, through_grazing=True
    )
    (graze,) = [p.summary() for p in branch.points]
    assert graze["kind"] == "grazing" and graze["note"] == "impact sequence (0, 0, 0, 0) → (1, 1, 0, 0)"
    assert branch.stopped.startswith("reached the end of the range")
    assert_branch_is_the_exact_one(g, branch.omega, branch.states, branch.multipliers, graze)
    assert all(branch.stable)


def test_without_the_option_the_branch_ends_at_the_grazing():
    g, system = Grazing(TE, LOAD, ZETA, "contact"), grazing_system("contact")
    w0, wg = g.grazing_omega() - HALF_RANGE, g.grazing_omega()
    (branch,) = floquet.continue_orbit(system, (w0, wg + HALF_RANGE), 1, g.virtual_section(w0), step=STEP)
    assert branch.stopped.startswith("grazing at Ω = ") and max(branch.omega) < wg


def grazing_config(damping: str, path: Path) -> Path:
    """The reference's system as a config file: the ks1991 preset with a constant stiffness at
    the stiffness scale, one TE harmonic and the reference's load and damping."""
    text = preset_path("ks1991").read_text()
    system = grazing_system(damping)
    head = text[: text.index("[system]")]
    values = tomllib.loads(text)["system"]
    keep = ("form", "half_backlash", "mass_pinion", "mass_gear")
    keep += tuple(k for k in values if k.startswith("bearing_"))
    lines = [f"{k} = {json.dumps(values[k])}" for k in keep]
    lines += [
        'stiffness = "constant"',
        f"constant_stiffness = {system.constant_stiffness!r}",
        'stiffness_scale = "model"',
        f"te_amplitude = {TE * system.half_backlash!r}",
        f"load_torque = {system.load_torque!r}",
        f"mesh_damping_ratio = {ZETA!r}",
        f'mesh_damping = "{damping}"',
    ]
    path.write_text(head + "[system]\n" + "\n".join(lines) + "\n")
    return path


def test_geardyn_continue_through_grazing_writes_the_exact_branch(tmp_path):
    g = Grazing(TE, LOAD, ZETA, "contact")
    wg, out = g.grazing_omega(), tmp_path / "out"
    config = grazing_config("contact", tmp_path / "grazing.toml")
    ends = [f"{wg - HALF_RANGE!r}", f"{wg + HALF_RANGE!r}"]
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "geardyn",
            "continue",
            "--config",
            str(config),
            "--from",
            ends[0],
            "--to",
            ends[1],
        ]
        + ["--step", str(STEP), "--through-grazing", "--json", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    (graze,) = [p for p in summary["bifurcations"] if p["branch"] == 0]
    assert graze["kind"] == "grazing"
    assert summary["branches"][0]["stopped"].startswith("reached the end of the range")
    ds = read_netcdf(out / "branch_0_P1.nc")
    mu = ds.multiplier_real.values + 1j * ds.multiplier_imag.values
    assert_branch_is_the_exact_one(g, list(ds.omega.values), list(ds.state.values), list(mu), graze)


def test_a_doubled_branch_through_its_grazings_ends_where_it_merges_back():
    """On the paper's preset the P-2 branch born at the first doubling of P-1 grazes, folds,
    grazes again and merges back into P-1 at the P-1 orbit's second doubling: there it ends (it
    would otherwise go on through the P-1 orbit onto the other half of the same P-2 orbit and
    retrace the branch, every bifurcation reported twice)."""
    import re

    from geardyn.jobs import commands as jobs

    system = gd.GearBearingSystem.from_preset("chen2026-chord")
    p1, p2 = floquet.continue_orbit(
        system,
        (0.952, 0.97),
        1,
        jobs.settled_guess(system, 0.952, 1),
        step=1e-3,
        switch_period_doubling=True,
        through_grazing=True,
    )
    doublings = [p.omega for p in p1.points if p.kind == "period_doubling"]
    assert len(doublings) == 2 and p2.period == 2
    assert p2.stopped.startswith("merged into the P-1 orbit"), p2.stopped
    merge = float(re.search(r"Ω ≈ ([0-9.]+)", p2.stopped)[1])
    assert merge == pytest.approx(doublings[1], abs=2e-5)  # observed 5e-6
    assert max(p2.omega) < doublings[1]
    assert "grazing" in [p.kind for p in p2.points]
    assert len({round(p.omega, 7) for p in p2.points}) == len(p2.points)  # none twice
