"""What a report runs: its resolution (what `--quick` reduces) and the Ω window of its
diagrams: the paper's, the values asked for (`--omega`), or around the pair's primary resonance."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from geardyn.engine.options import OMEGA_MAX, OMEGA_MIN, check_omegas
from geardyn.figures import plots
from geardyn.io.datasets import write_netcdf
from geardyn.io.paper import is_paper_config
from geardyn.studies.report.basis import system_of
from geardyn.studies.report.document import Report


@dataclass
class Resolution:
    """What `--quick` reduces (same code paths)."""

    points: int = 1001
    transient: int = 500
    record: int = 200
    lyapunov: int = 200
    aperiodic_periods: int = 100_000
    response_transient: int = 500
    response_periods: int = 100
    rk4_points: int = 201
    continuation_step: float = 1e-3
    resonance_transient: int = 300  # the coarse frequency response that finds another pair's window
    resonance_record: int = 100
    basin_resolution: int = 16  # initial states per axis of each paper state's basin map

    @classmethod
    def quick(cls) -> Resolution:
        return cls(
            points=61,
            transient=150,
            record=48,
            lyapunov=40,
            aperiodic_periods=2000,
            response_transient=150,
            response_periods=30,
            rk4_points=31,
            resonance_transient=100,
            resonance_record=40,
            basin_resolution=6,
        )


#: The paper's motion states (Fig. 11); per state its basin map: about BASIN_PERIODS integrated
#: per initial state (most are captured within a few rounds; a chaotic one takes ≥ 1024) and
#: BASIN_ATTRACTORS attractors measured over the aperiodic record (measured on the paper
#: stiffness: 1–3 per state).
PAPER_STATE_NAMES = ("P-1", "P-2", "P-4", "P-8", "quasi-periodic", "chaotic")
BASIN_PERIODS, BASIN_ATTRACTORS = 600, 2

#: The Ω window of the paper's diagrams (Fig. 6), analysed when the report is compared with it.
PAPER_WINDOW = (0.95, 1.0)
#: Another pair's window: where its up sweep enters the impacting band of its primary resonance,
#: found by a coarse frequency response over RESONANCE_SEARCH: the start of the longest run of
#: values whose disengagement ratio is at least half its largest, from WINDOW_BELOW grid steps
#: below it to WINDOW_ABOVE above (chen2026-chord: 0.94–1.00, about the paper's 0.95–1.0). Without
#: contact loss anywhere, the band around the largest RMS DTE where it is at least 1/√2 of it.
RESONANCE_SEARCH = "0.5:1.5:51"
WINDOW_BELOW, WINDOW_ABOVE = 2, 1
HALF_POWER = 1 / math.sqrt(2)


@dataclass
class Window:
    """The Ω values of the report's diagrams and why they are these."""

    grid: np.ndarray
    basis: str

    @property
    def start(self) -> float:
        return float(self.grid.min())

    @property
    def stop(self) -> float:
        return float(self.grid.max())


def longest_run(mask: np.ndarray) -> tuple[int, int] | None:
    """(first, last) index of the longest run of True, the first of equal ones; None if none."""
    best, k = None, 0
    while k < mask.size:
        if mask[k]:
            j = k
            while j + 1 < mask.size and mask[j + 1]:
                j += 1
            if best is None or j - k > best[1] - best[0]:
                best = (k, j)
            k = j
        k += 1
    return best


def resonance_entry(omega: np.ndarray, disengagement: np.ndarray, rms: np.ndarray) -> tuple[int, int, str]:
    """Indices (first, last) of the window on the coarse grid, and the rule that chose them."""
    n = omega.size
    top = np.nanmax(disengagement) if np.isfinite(disengagement).any() else 0.0
    if top > 0:
        first, _ = longest_run(disengagement >= top / 2)
        rule = (
            f"the up sweep enters the impacting band of the primary resonance at Ω = {omega[first]:.2f} "
            f"(the start of the longest run of values separated at least half as long as the most, "
            f"{top:.2f} of the time)"
        )
        return max(first - WINDOW_BELOW, 0), min(first + WINDOW_ABOVE, n - 1), rule
    peak = int(np.nanargmax(rms))
    lo, hi = longest_run(rms >= HALF_POWER * rms[peak]) or (peak, peak)
    rule = (
        f"no contact loss: the band where the RMS DTE is at least 1/√2 of its peak at Ω = {omega[peak]:.2f}"
    )
    return max(lo - 1, 0), min(hi + 1, n - 1), rule


def resonance_window(rep: Report, config: dict, res: Resolution, threads) -> tuple[Window, str]:
    """Another pair's window (`resonance_entry` on a coarse frequency response over
    RESONANCE_SEARCH), with the figure of the frequency response it was read from."""
    from geardyn.analysis.frequency import frequency_response
    from geardyn.analysis.intervals import parse_range

    grid = parse_range(RESONANCE_SEARCH)
    fr = frequency_response(
        system_of(config, "dtvms"),
        grid,
        transient=res.resonance_transient,
        record=res.resonance_record,
        threads=threads,
    )
    write_netcdf(fr.drop_vars("section_state"), rep.out / "data" / "frequency_response_coarse.nc")
    up = fr.sel(direction="up")
    lo, hi, rule = resonance_entry(grid, up.disengagement_ratio.values, up.dte_rms.values)
    basis = (
        f"{rule}, in a coarse frequency response ({grid.size} values of Ω from {grid[0]:g} to "
        f"{grid[-1]:g}, up and down, {res.resonance_transient} + {res.resonance_record} periods per value)"
    )
    window = Window(np.round(np.linspace(grid[lo], grid[hi], res.points), 6), basis)
    figure = rep.figure(
        "frequency_response_coarse",
        plots.plot_frequency_response({"": fr}),
        f"The coarse frequency response the window Ω = {window.start:.2f}–{window.stop:.2f} of the "
        "diagrams is read from: RMS DTE up (solid) and down (dashed); below, max F / W beside ISO "
        "6336-1's K_v.",
    )
    return window, figure


def window_range() -> tuple[float, float]:
    """The Ω a report's window may span: the core's range less one arclength step of the
    report's continuation at each end (Resolution.continuation_step, the same at any
    resolution), where its predictor, its Ω derivative by central differences and the switch onto
    a doubled branch step beyond the window (at Ω = 0.001 the report ran all its parts, then
    failed in the last with the core's refusal of Ω = 0.0009999)."""
    margin = Resolution().continuation_step
    return OMEGA_MIN + margin, OMEGA_MAX - margin


def check_window_request(config: dict, compare_paper: bool, omega):
    """The Ω values asked for a report's diagrams (None: its default window), checked: inside
    the range the report can analyse (`window_range`), at least two, and only for a report not
    compared with the paper."""
    if omega is None:
        return None
    if compare_paper or is_paper_config(config):
        lo, hi = PAPER_WINDOW
        raise ValueError(
            f"--omega: a report compared with the paper analyses the paper's window Ω = {lo:g}–{hi:g}; "
            "give --omega only for another configuration, without --compare-paper"
        )
    grid = check_omegas(omega, "--omega")
    lo, hi = window_range()
    if grid.min() < lo or grid.max() > hi:
        shown = f"{grid.min():g}" if grid.min() < lo else f"{grid.max():g}"
        raise ValueError(
            f"--omega: Ω = {shown} is outside [{lo:g}, {hi:g}], the Ω (dimensionless, ω_h/ω_n) a report "
            f"can analyse: its continuation steps up to {lo - OMEGA_MIN:g} beyond its window, inside "
            f"the core's [{OMEGA_MIN:g}, {OMEGA_MAX:g}]"
        )
    if np.unique(grid).size < 2:
        raise ValueError(f"--omega: a diagram needs at least 2 distinct values of Ω, got {grid.size}")
    return np.sort(np.unique(grid))


def window_of(rep: Report, config: dict, res: Resolution, threads, omega) -> tuple[Window, str]:
    """The report's Ω window and the Markdown that states it: the paper's for a report compared
    with the paper, else `omega` when given, else around the pair's primary resonance."""
    if rep.paper:
        grid = np.round(np.linspace(*PAPER_WINDOW, res.points), 6)
        return Window(grid, "the paper's window (Fig. 6)"), ""
    if omega is not None:
        return Window(np.asarray(omega, dtype=float), "as given (--omega)"), ""
    return resonance_window(rep, config, res, threads)


#: What a report part takes beside its trajectories, measured on `paper --quick --one-basis`
#: (18 s in all): the stiffness part (its potential-energy stiffness, Fourier fits and figures:
#: 3 s), and each of its ~25 figures drawn and saved (~0.25 s).
STIFFNESS_SECONDS, REPORT_FIGURES, FIGURE_SECONDS = 3.0, 25, 0.25
#: Responses a report part runs (per stiffness model, one per state it shows: the paper's six).
REPORT_RESPONSES = 12


def report_estimate(config: dict, quick: bool, omega, threads, parts: int = 1, compare_paper: bool = False):
    """What `geardyn paper` takes (a geardyn.jobs.sizing.Estimate), from what each part runs at
    its resolution: the coarse frequency response that finds another pair's window, the
    diagrams of both stiffness models up and down, the responses, the long runs of the
    aperiodic states, the RK4 finding and the continuation over the window; `parts` reports
    (2: the chen2026 preset's both bases). The window is `omega`, else the paper's for a report
    compared with it, else unknown before the coarse run: sized as the paper's, about Ω = 1."""
    from geardyn.engine.options import DATASET_COPIES
    from geardyn.engine.simulate import response_bytes
    from geardyn.jobs import sizing
    from geardyn.model.system import STATE_NAMES

    res = Resolution.quick() if quick else Resolution()
    lo, hi = PAPER_WINDOW if omega is None else (float(np.min(omega)), float(np.max(omega)))
    grid = np.linspace(lo, hi, res.points)
    diagram = res.transient + res.record + res.lyapunov
    seconds = 2 * sizing.sweep_seconds(grid, 2, diagram, threads)
    if omega is None and not (compare_paper or is_paper_config(config)):
        from geardyn.analysis.intervals import parse_range

        coarse = res.resonance_transient + res.resonance_record
        seconds += sizing.sweep_seconds(parse_range(RESONANCE_SEARCH), 2, coarse, threads)
    response = (res.response_transient, res.response_periods, 128)
    seconds += REPORT_RESPONSES * sizing.response_seconds(grid, *response)
    aperiodic = res.transient + res.aperiodic_periods  # the long runs of chaos and quasi-periodic motion
    seconds += 2 * sizing.core_seconds(aperiodic, 1, grid)
    rk4 = np.linspace(lo, hi, res.rk4_points)
    seconds += 2 * sizing.sweep_seconds(rk4, 1, res.transient + res.record, threads)
    seconds += sizing.branch_seconds(lo, hi, 1, res.continuation_step)
    if compare_paper or is_paper_config(config):  # every attractor at the paper's six states
        points = len(PAPER_STATE_NAMES) * res.basin_resolution**2
        seconds += sizing.core_seconds(points * BASIN_PERIODS, threads, grid)
        seconds += len(PAPER_STATE_NAMES) * BASIN_ATTRACTORS * sizing.core_seconds(aperiodic, 1, grid)
    seconds += STIFFNESS_SECONDS + REPORT_FIGURES * FIGURE_SECONDS
    system = system_of(config, "dtvms")
    sweep = sizing.sweep_dataset_bytes(system, res.points, 2, res.record)
    samples = {"time": 128 * res.response_periods, "event": 0, "strobe": 0}
    responses = REPORT_RESPONSES * response_bytes(len(STATE_NAMES[system.form]), samples)
    disk = {
        "datasets": parts * (3 * sweep + responses),
        "figures": parts * REPORT_FIGURES * sizing.FIGURE_BYTES,
    }
    what = f"the report{' on both stiffness bases' if parts > 1 else ''} ({res.points} values of Ω)"
    memory = DATASET_COPIES * sweep + 2 * sweep  # one diagram built, both held
    return sizing.Estimate(what, memory, sum(disk.values()), parts * seconds, disk)
