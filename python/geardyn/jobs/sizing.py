"""What a request takes before it runs: memory, disk and time, from the layout of its results.

Every subcommand sizes its request with this module before it writes anything (`check`): a
request above the memory limit (`options.memory_limit`, GEARDYN_MEMORY_LIMIT) or above the free
space of its output directory is refused with the estimate; one that takes longer than
ANNOUNCE_S is announced at once (`Estimate.text`), and its progress shown while it runs.

The byte counts come from the results' own layout: a sweep's from a skeleton of its result (the
same code path at a size of one or two values, milliseconds), which gives its variables, dtypes
and dimensions (`dataset_bytes` scales it to the request's sizes); a response's from its known
layout (`engine.simulate.response_bytes`, no dataset built: a refused request costs no import of
xarray) and the core's count of its output (`engine.options.response_memory`, the one estimate
the API's `check_memory` refuses with too); a Zarr map's from its variable table. The NetCDF
files geardyn writes are uncompressed, so a file is its variables' bytes plus a small overhead;
text takes TEXT_BYTES per value beyond its characters.

The time is mesh periods × `seconds_per_period(Ω)` over the threads: RHS evaluations per period
(`rhs_per_period`: RHS_FLOOR + RHS_AT_UNIT_OMEGA · Ω^−RHS_EXPONENT, since a mesh period spans 1/Ω
natural periods whose dynamics the steps follow, the quasi-static motion below Ω ≈ 0.1 taking
longer steps, and the mesh's breakpoints and events setting a floor per period) × SECONDS_PER_RHS;
recorded samples add SECONDS_PER_SAMPLE each. Measured on the 2-core machine (shared), one
thread: RHS per period of `gd.simulate` on chen2026 and ks1991 at Ω = 0.002–20 (the law within
0.6–2.1 of every one); a plain period (`geardyn disengagement --periods 50000 --json`, its
core_time_s) 19.6, 17.9, 8.7, 5.5 µs at Ω = 0.3, 0.5, 1, 2, a sweep's (`gd.bifurcation` of 20
and 80 values, the difference per period: transient, record and the Lyapunov estimate of its
chaotic values) 31, 33, 12.6, 8.9 µs, against 18, 13.3, 9.5, 7.2 µs estimated: within a factor of
2.5 either way ("about": within a factor of a few; docs/performance.md).
"""

from __future__ import annotations

import math
import shutil
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from geardyn.engine.options import DATASET_COPIES

#: Core seconds per RHS evaluation (dop853 on the 3-DOF model: 30–41 ns measured on chen2026
#: and ks1991 at Ω = 0.3–2, from their solver_wall_time_s / solver_rhs_evals; docs/performance.md
#: 30–34 ns on the reference machine).
SECONDS_PER_RHS = 35e-9
#: RHS evaluations per mesh period (`rhs_per_period`), dop853 at rtol 1e-8: a fit of the counts
#: of chen2026 and ks1991 at Ω = 0.002–20 (25018 and 15446 at Ω = 0.002, 172 and 277 at Ω = 1,
#: 142 and 214 at Ω = 20; least squares in log: 116 + 147 Ω^−0.83).
RHS_FLOOR, RHS_AT_UNIT_OMEGA, RHS_EXPONENT = 120, 150, 0.8
#: Seconds per recorded sample beyond the integration (the dense output there, its row of the
#: dataset): chen2026 at Ω = 1, 128 samples per period: 20 µs per period against 8.7 without.
SECONDS_PER_SAMPLE = 1e-7
#: A variable-length text value in an HDF5 file beyond its characters: its reference and heap
#: entry, and the typical note or message (a skeleton's are empty). Measured: a 1000-value sweep's
#: file is 1.67 MB, its numbers 1.25 MB, for its three texts per value.
TEXT_BYTES = 140
#: Characters of one number in a CSV row, on average (shortest repr of a float64, separator).
CSV_FIELD_BYTES = 17
#: Seconds to write one byte of the time-series tables (`jobs.write_response_tables`: a 35 MB
#: CSV of 2000 periods × 64 samples, with its Parquet, in 4.2 s on the 2-core machine, shared).
CSV_SECONDS_PER_BYTE = 1.2e-7
#: A sweep's lead-in (analysis.sweep.start: the start of its chain below the grid, found and
#: led in to it), in values of the sweep: measured 0.05–2.9 s at Ω = 2–0.3, 0.4 s at Ω = 1,
#: about 35 values of 900 periods there.
LEAD_IN_VALUES = 40
#: Shooting an orbit (Newton on the tangent flow, its minimal period, its dataset), in plain mesh
#: periods per period of the orbit: 2–4 ms measured at P-1, Ω = 0.5–2.
SHOOTING_PERIODS = 300
#: A point of a continued branch (the corrector's shootings, ∂G/∂Ω by central differences, the
#: half-period shift, the orbit's section points, refinements), in plain mesh periods per period
#: of the orbit: 33 ms per point measured at Ω = 0.95, 65 ms at Ω = 0.5 (P-1).
CONTINUATION_PERIODS = 4000
#: Bytes of the figures a command draws (PNG, a few hundred kB each).
FIGURE_BYTES = 500_000
#: A request estimated to take longer than this (seconds) is announced when it starts.
ANNOUNCE_S = 10.0


@dataclass(frozen=True)
class Estimate:
    """What a request needs: bytes of memory and of disk (what it writes under --out) and
    seconds; `parts` names the disk's files (name → bytes), shown in the message."""

    what: str
    memory: int
    disk: int
    seconds: float
    parts: dict[str, int] = field(default_factory=dict)

    def text(self) -> str:
        files = ", ".join(f"{k} {human_bytes(v)}" for k, v in self.parts.items() if v)
        disk = f"{human_bytes(self.disk)} on disk" + (f" ({files})" if files else "")
        return f"{self.what}: about {human_bytes(self.memory)} of memory, {disk}, {human_time(self.seconds)}"


def human_bytes(n: float) -> str:
    for unit, size in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{int(n)} B"


def human_time(s: float) -> str:
    if s < 1:
        return "under a second"
    for unit, size in (("days", 86400), ("h", 3600), ("min", 60)):
        if s >= size:
            return f"~{s / size:.3g} {unit}"
    return f"~{s:.2g} s"


def variable_bytes(dims: tuple[str, ...], values, sizes: dict[str, int]) -> int:
    """Bytes of one variable of dimensions `dims` and `values` with its dimensions resized to
    `sizes` (others kept)."""
    values = np.asarray(values)
    count = math.prod(sizes.get(d, n) for d, n in zip(dims, values.shape, strict=True))
    if values.dtype.kind in "UOS":  # variable-length text: its characters and a heap entry each
        chars = np.mean([len(str(v).encode()) for v in values.ravel()]) if values.size else 0
        return int(count * (TEXT_BYTES + chars))
    return count * values.dtype.itemsize


def dataset_bytes(ds, sizes: dict[str, int], skip: tuple[str, ...] = ()) -> int:
    """Bytes of `ds`'s variables and coordinates at the dimension sizes `sizes` (a skeleton
    of the result scaled to the request), without those in `skip`."""
    every = {**ds.coords, **ds.data_vars}
    return variables_bytes({k: (v.dims, v.values) for k, v in every.items()}, sizes, skip)


def variables_bytes(variables: dict[str, tuple], sizes: dict[str, int], skip: tuple[str, ...] = ()) -> int:
    """`dataset_bytes` of a dataset's {name: (dims, values)} (a skeleton not built as one)."""
    return sum(
        variable_bytes(dims, values, sizes) for k, (dims, values) in variables.items() if k not in skip
    )


def csv_bytes(columns: int, rows: int) -> int:
    return columns * rows * CSV_FIELD_BYTES


def rhs_per_period(omega) -> np.ndarray:
    """RHS evaluations of a mesh period at Ω (values of the core's range; others at its ends)."""
    from geardyn.engine.options import OMEGA_MAX, OMEGA_MIN

    w = np.clip(np.asarray(omega, dtype=float), OMEGA_MIN, OMEGA_MAX)
    return RHS_FLOOR + RHS_AT_UNIT_OMEGA * w**-RHS_EXPONENT


def seconds_per_period(omega=1.0) -> float:
    """Core seconds of one mesh period of a trajectory at Ω (a grid of Ω: the mean over its
    values): `rhs_per_period` RHS evaluations of SECONDS_PER_RHS each."""
    return SECONDS_PER_RHS * float(np.mean(rhs_per_period(omega)))


def core_seconds(periods: float, threads: int | None = None, omega=1.0) -> float:
    """Seconds of `periods` mesh periods of trajectories at Ω `omega` (a grid: its values alike),
    spread over `threads` (default all cores)."""
    import os

    return periods * seconds_per_period(omega) / max(1, threads or os.cpu_count() or 1)


def free_space(directory: Path) -> int:
    """Free bytes where `directory` would be created (its nearest existing ancestor)."""
    place = Path(directory).absolute()
    while not place.exists() and place != place.parent:
        place = place.parent
    return shutil.disk_usage(place).free


def refusal(estimate: Estimate, out: Path | None, option: str = "--out") -> str | None:
    """Why `estimate` cannot run (None if it can): above the memory limit, or more than the free
    space where `out` is."""
    from geardyn.engine.options import memory_limit

    limit, source = memory_limit()
    if limit is not None and estimate.memory > limit:
        return (
            f"{estimate.text()}: more memory than the limit of {human_bytes(limit)} ({source}); "
            "ask for fewer values, periods or samples"
        )
    if out is not None and estimate.disk > (free := free_space(out)):
        return (
            f"{estimate.text()}: more than the {human_bytes(free)} free at {option} {out}; "
            "ask for fewer values, periods or samples, or write elsewhere"
        )
    return None


# -- the requests of the subcommands ----------------------------------------------------------
def sweep_dataset_bytes(system, n: int, directions: int, record: int, signal: bool = False) -> int:
    """Bytes of a sweep's dataset of `n` values in `directions`, `record` section points each at
    most: its skeleton (geardyn.analysis.sweep.skeleton) scaled to that size."""
    from geardyn.analysis.sweep import skeleton

    return variables_bytes(skeleton(system, signal), {"direction": directions, "omega": n, "sample": record})


def sweep_seconds(grid, directions: int, periods: int, threads) -> float:
    """Every value of the Ω `grid` in every direction, `periods` mesh periods each (transient,
    record and, for aperiodic values, at most the Lyapunov estimate's), and the lead-in of its
    chain (one thread)."""
    lead_in = core_seconds(LEAD_IN_VALUES * periods, 1, np.min(grid))
    return core_seconds(len(grid) * directions * periods, threads, grid) + lead_in


def bifurcation(systems, grid, directions: int, periods: int, record: int, threads=None) -> Estimate:
    """`geardyn bifurcation` over the Ω values `grid`: per stiffness model (`systems`) a
    checkpoint (its chains and partial.nc, each about the dataset's size) and bifurcation_MODEL.nc."""
    n = len(grid)
    data = [sweep_dataset_bytes(s, n, directions, record) for s in systems]
    parts = {"checkpoints": 2 * sum(data), "datasets": sum(data), "figures": 2 * FIGURE_BYTES}
    seconds = len(systems) * sweep_seconds(grid, directions, periods, threads)
    what = f"{n} values × {directions} direction(s) × {len(systems)} stiffness model(s)"
    return Estimate(what, DATASET_COPIES * max(data), sum(parts.values()), seconds, parts)


def frequency_response(system, grid, directions: int, periods: int, record: int, threads=None) -> Estimate:
    """`geardyn frequency-response` over the Ω values `grid`: its checkpoint (chains and
    partial.nc), the curves' frequency_response.nc and .csv (a few numbers per value)."""
    n = len(grid)
    data = sweep_dataset_bytes(system, n, directions, record, signal=True)
    parts = {"checkpoint": 2 * data, "curves": 2 * csv_bytes(32, n * directions), "figures": 2 * FIGURE_BYTES}
    what = f"{n} values × {directions} direction(s)"
    seconds = sweep_seconds(grid, directions, periods, threads)
    return Estimate(what, DATASET_COPIES * data, sum(parts.values()), seconds, parts)


def response_run(transient: int, periods: int, samples: int):
    """The core's Run of a response as sized (its events recorded); counts the job refuses are
    its to refuse, sized here at their least."""
    from geardyn.engine.options import MAX_SAMPLES_PER_PERIOD, Run

    samples = min(max(0, samples), MAX_SAMPLES_PER_PERIOD)
    return Run(
        transient=max(0, transient), periods=max(1, periods), samples_per_period=samples, record_events=True
    )


def response_seconds(omega, transient: int, periods: int, samples: int) -> float:
    """One trajectory of `transient` + `periods` mesh periods at Ω, `samples` per recorded period."""
    return core_seconds(transient + periods, 1, omega) + SECONDS_PER_SAMPLE * periods * samples


def response(
    system, omega: float, transient: int, periods: int, samples: int, csv_stride: int | None
) -> Estimate:
    """`geardyn response` at Ω: response.nc (every sample), time_series.csv and .parquet (every
    `csv_stride`-th sample; None: none), spectrum.csv and the figures; from the response's known
    layout (engine.simulate.response_bytes), no response built."""
    from geardyn.engine.options import response_memory
    from geardyn.engine.simulate import response_bytes, response_columns
    from geardyn.io.datasets import _has_pyarrow
    from geardyn.model.system import STATE_NAMES

    n_state = len(STATE_NAMES[system.form])
    rows = max(0, periods) * max(0, samples)
    data = response_bytes(n_state, {"time": rows, "strobe": periods, "event": 2 * periods})
    columns = response_columns(n_state)
    table = 0 if csv_stride is None else -(-rows // csv_stride)
    parts = {
        "response.nc": data,
        "time_series.csv": csv_bytes(columns, table),
        "time_series.parquet": 8 * columns * table if _has_pyarrow() else 0,
        "spectrum.csv": csv_bytes(3, rows // 2),
        "figures": 5 * FIGURE_BYTES,
    }
    seconds = response_seconds(omega, transient, periods, samples) + CSV_SECONDS_PER_BYTE * (
        parts["time_series.csv"] + parts["spectrum.csv"]
    )
    what = f"{periods} periods × {samples} samples"
    memory = response_memory(response_run(transient, periods, samples), n_state)
    return Estimate(what, memory, sum(parts.values()), seconds, parts)


def disengagement(omega: float, transient: int, periods: int) -> Estimate:
    """`geardyn disengagement` at Ω: one long trajectory; it keeps its last STROBE_WINDOW section
    points."""
    from geardyn.jobs.response import STROBE_WINDOW

    memory = DATASET_COPIES * STROBE_WINDOW * 8 * 16
    seconds = core_seconds(transient + periods, 1, omega)
    return Estimate(f"{transient + periods} periods", memory, 10_000, seconds)


def damage(omega: float, cases: int, repeat: int, transient: int, revolutions: int, samples: int) -> Estimate:
    """`geardyn damage` at Ω: per case a response over `revolutions` of `repeat` mesh periods
    after `transient` of them, one at a time; it keeps the case's revolution average and spectra."""
    from geardyn.engine.options import response_memory
    from geardyn.model.system import STATE_NAMES

    per_case = response_run(transient * repeat, revolutions * repeat, samples)
    kept = 8 * 8 * cases * repeat * samples
    states = max(len(names) for names in STATE_NAMES.values())  # the largest form's, at most
    memory = response_memory(per_case, states) + kept
    parts = {"damage.nc": kept, "indicators.csv": csv_bytes(16, cases)}
    seconds = cases * response_seconds(omega, transient * repeat, revolutions * repeat, samples)
    what = f"{cases} cases × {transient + revolutions} revolutions of {repeat} mesh periods"
    return Estimate(what, memory, sum(parts.values()) + 2 * FIGURE_BYTES, seconds, parts)


def parameter_map(points: int, periods: int, threads=None, omega=1.0) -> Estimate:
    """`geardyn map`: per point the variables of the store (maps.VARIABLES, a done flag and a
    message); the Zarr store is compressed, so its size is at most this. `omega`: its Ω axis
    (or its one Ω)."""
    from geardyn.analysis.maps import VARIABLES

    per_point = sum(np.dtype(dt).itemsize for dt, _, _ in VARIABLES.values()) + 1 + TEXT_BYTES
    store = points * per_point
    return Estimate(
        f"{points} points",
        DATASET_COPIES * store,
        store,
        core_seconds(points * periods, threads, omega),
        {"store": store},
    )


def orbit(omega: float, period: int) -> Estimate:
    """`geardyn orbit` at Ω: its guess (a short sweep up to Ω, jobs.orbits.guess_grid) and the
    shooting; orbit.nc (one period of samples), orbit.json and two figures."""
    from geardyn.jobs.orbits import GUESS_RECORD, GUESS_TRANSIENT, GUESS_VALUES, guess_grid

    period = max(1, period)
    guess = core_seconds(GUESS_VALUES * (GUESS_TRANSIENT + GUESS_RECORD * period), 1, guess_grid(omega))
    seconds = guess + core_seconds(SHOOTING_PERIODS * period, 1, omega)
    return Estimate(f"the P-{period} orbit at Ω = {omega:g}", 10**7, 2 * FIGURE_BYTES + 10**6, seconds)


def branch_points(start: float, end: float, step: float) -> float:
    """Points of the branches continued from Ω = `start` to `end` in arclength steps `step`:
    about 1.5 × twice the range's steps (the steps adapt and halve, a grazing is refined, a
    doubled branch switched to), at most max_points (400); 155 measured from 0.952 to 0.99,
    126 from 0.5 to 0.6 (P-1, step 1e-3)."""
    steps = abs(end - start) / step if step > 0 else 0.0
    return 1.5 * min(400, 2 * steps)


def branch_seconds(start: float, end: float, period: int, step: float) -> float:
    """Continuing the P-`period` orbit from Ω = `start` to `end` (`branch_points`)."""
    points = branch_points(start, end, step)
    return core_seconds(points * CONTINUATION_PERIODS * max(1, period), 1, np.linspace(start, end, 11))


def continuation(system, start: float, end: float, period: int, step: float, threads=None) -> Estimate:
    """`geardyn continue` from Ω = `start` to `end`: its guess, the branches (`branch_points`),
    the brute-force sweep beneath them (bifurcation.nc) and the figures."""
    from geardyn.jobs.orbits import COMPARISON, COMPARISON_VALUES

    period = max(1, period)
    grid = np.linspace(*sorted((start, end)), COMPARISON_VALUES)
    sweep = sweep_seconds(grid, 1, sum(COMPARISON.values()), threads)
    seconds = orbit(start, period).seconds + branch_seconds(start, end, period, step) + sweep
    data = sweep_dataset_bytes(system, COMPARISON_VALUES, 1, COMPARISON["record"])
    branches = int(branch_points(start, end, step)) * 2000
    parts = {"bifurcation.nc": data, "branches": branches, "figures": 2 * FIGURE_BYTES}
    what = f"the P-{period} branch from Ω = {start:g} to {end:g}"
    return Estimate(what, DATASET_COPIES * data, sum(parts.values()), seconds, parts)
