"""The periodic-orbit jobs (`geardyn orbit`, `geardyn continue`): shooting from a guess the sweep
settles on, Floquet multipliers, continuation branches and their figures."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from geardyn.io.datasets import config_attrs, config_summary, to_json, write_netcdf
from geardyn.io.outdir import result_files, write_text
from geardyn.jobs.common import system_of

#: The sweep a shooting guess comes from (`settled_guess`): its values up to Ω, mesh periods discarded per
#: value, and recorded per period n of the orbit.
GUESS_VALUES, GUESS_TRANSIENT, GUESS_RECORD = 11, 500, 16
#: The brute-force sweep `geardyn continue` draws its branches over: values, and its periods.
COMPARISON_VALUES = 201
COMPARISON = {"transient": 500, "record": 100, "lyapunov_periods": 200}


def guess_grid(omega: float) -> np.ndarray:
    """The Ω values of a shooting guess's sweep: from 0.05 below Ω (inside the core's range) up to it."""
    from geardyn.engine.options import OMEGA_MIN

    return np.linspace(max(OMEGA_MIN, omega - 0.05), omega, GUESS_VALUES)


def settled_guess(system, omega, period, transient=GUESS_TRANSIENT):
    """A shooting guess: the state after a continuation sweep up to Ω from 0.05 below (settles on
    the attractor an up sweep shows there; a start from rest right at Ω can wander chaotically
    for thousands of periods first)."""
    from geardyn.analysis.floquet import orbit_guess
    from geardyn.analysis.sweep import bifurcation as sweep

    record = GUESS_RECORD * period
    ds = sweep(
        system,
        guess_grid(omega),
        transient=transient,
        record=record,
        lyapunov_periods=0,
        chain_length=GUESS_VALUES,
    )
    return orbit_guess(ds, omega)


def orbit(config: dict, out: Path, omega: float, period: int = 1, stiffness: str | None = None) -> dict:
    """Periodic orbit by shooting: multipliers, stability, impact sequence (orbit.nc, orbit.json,
    the summary returned); figures. An orbit that repeats after fewer periods than asked is
    reported with its minimal period (and a warning): its multipliers over `period` periods
    would be powers of the true ones."""
    from geardyn.analysis.floquet import (
        check_period,
        check_shootable,
        minimal_period,
        orbit_dataset,
        periodic_orbit,
    )
    from geardyn.figures import plots

    out = Path(out)
    system = system_of(config, stiffness)
    check_shootable(system)  # before the guess's transient
    check_period(period)
    orb = periodic_orbit(system, omega, period, settled_guess(system, omega, period))
    warnings = []
    minimal = minimal_period(system, orb)
    if minimal < period:
        warnings.append(
            f"the P-{period} orbit found repeats after {minimal} mesh period(s): it is the P-{minimal} "
            f"orbit (reported; its multipliers over {period} periods would be these to the power "
            f"{period // minimal}); another P-{period} orbit needs another guess"
        )
        orb = periodic_orbit(system, omega, minimal, orb.state)
        period = minimal
    ds = orbit_dataset(system, orb).assign_attrs(config_attrs(config))
    write_netcdf(ds, out / "orbit.nc")
    plots.save(
        plots.plot_multipliers({f"P-{period}, Ω = {omega:g}": orb.multipliers}, ds.attrs),
        out / "multipliers.png",
    )
    plots.save(plots.plot_phase_portrait(ds), out / "orbit_phase_portrait.png")
    summary = {"config": config_summary(config), **orb.summary(), "warnings": warnings}
    write_text(out / "orbit.json", to_json(summary) + "\n")
    return {**summary, "files": result_files(out)}


def continuation(
    config: dict,
    out: Path,
    omega_start: float,
    omega_end: float,
    period: int = 1,
    stiffness: str | None = None,
    step: float = 1e-3,
    switch: bool = True,
    sweep_points: int = COMPARISON_VALUES,
    threads: int | None = None,
    through_grazing: bool = False,
) -> dict:
    """Continuation from Ω_start to Ω_end: branches, bifurcation points, figures over a sweep;
    `through_grazing`: past a grazing with the changed impact sequence (`continue_orbit`)."""
    from geardyn.analysis.floquet import check_period, check_shootable, continue_orbit
    from geardyn.analysis.sweep import bifurcation as sweep
    from geardyn.figures import plots

    out = Path(out)
    system = system_of(config, stiffness)
    check_shootable(system)  # before the guess's transient
    check_period(period)
    out.mkdir(parents=True, exist_ok=True)
    branches = continue_orbit(
        system,
        (omega_start, omega_end),
        period,
        settled_guess(system, omega_start, period),
        step=step,
        switch_period_doubling=switch,
        through_grazing=through_grazing,
    )
    lo, hi = sorted((omega_start, omega_end))
    bf = sweep(system, np.linspace(lo, hi, sweep_points), **COMPARISON, threads=threads)
    bf = bf.assign_attrs(config_attrs(config))
    write_netcdf(bf, out / "bifurcation.nc")
    for k, br in enumerate(branches):
        write_netcdf(
            br.to_dataset(system).assign_attrs(config_attrs(config)), out / f"branch_{k}_P{br.period}.nc"
        )
    plots.save(plots.plot_branches(branches, bf), out / "branches.png")
    points = [
        {
            **p.summary(),
            "omega_text": p.omega_text,
            "branch": k,
            "period": br.period,
            "multipliers_abs": np.abs(p.multipliers).tolist(),
        }
        for k, br in enumerate(branches)
        for p in br.points
    ]
    mults = {
        f"{p['kind']} Ω={p['omega']:.5f}": branches[p["branch"]].points[i].multipliers
        for i, p in enumerate([q for q in points if q["branch"] == 0][:4])
    }
    if mults:
        plots.save(plots.plot_multipliers(mults, bf.attrs), out / "multipliers_at_bifurcations.png")
    return {
        "config": config_summary(config),
        "bifurcations": points,
        "branches": [{"period": b.period, "points": len(b.omega), "stopped": b.stopped} for b in branches],
        "files": result_files(out),
    }
