"""The options every analysis shares, and the names and codes the core defines.

The core's option classes (`geardyn._core.Solver`, `Run`, `Classify`, `Sweep`) are the one
source of the solver and classification defaults; they are keyword-only and validate with the
core's own checks, so a misspelt option is an error, never silently ignored. This module adds
what is Python policy: the default record of a classification (transient, record and Lyapunov
periods, the same for every sweep, map and response) and the memory limit of a request.
"""

from __future__ import annotations

import math
import os

import geardyn._core as _core

Solver = _core.Solver
Run = _core.Run
Classify = _core.Classify

EVENT_KINDS: tuple[str, ...] = tuple(_core.EVENT_KINDS)
MODES: tuple[str, ...] = tuple(_core.MODES)
#: Integration methods by name, and the default (the core's).
METHODS: tuple[str, ...] = tuple(_core.METHODS)
DEFAULT_METHOD: str = _core.Solver().method
OBSERVABLES: tuple[str, ...] = tuple(_core.OBSERVABLES)
SIGNAL_COLUMNS: tuple[str, ...] = tuple(_core.SIGNAL_COLUMNS)
FAILURE_NAMES: tuple[str, ...] = tuple(_core.FAILURE_NAMES)
#: The columns of a record's batch statistics (periods, time per contact mode, event counts).
BATCH_COLUMNS: tuple[str, ...] = tuple(_core.BATCH_COLUMNS)
MOTION_NAMES: dict[int, str] = dict(_core.MOTION_CODES)
SETTLED_NAMES: dict[int, str] = dict(_core.SETTLED_CODES)
#: The fewest section points the settledness check can judge (it compares the record's halves).
SETTLE_MIN_POINTS: int = _core.SETTLE_MIN_POINTS
#: The longest period n a record is classified P-n with.
MAX_PERIOD: int = _core.MAX_PERIOD
#: The most samples per mesh period a run records.
MAX_SAMPLES_PER_PERIOD = 1 << 20

#: Mesh periods a response records by default.
RESPONSE_PERIODS = 100
#: Mesh periods a single response (`gd.simulate`, `geardyn response`, `disengagement`) discards
#: by default. It starts from rest, not from a neighbour's attractor as a sweep does, and from
#: rest chen2026 at Ω = 0.95 wanders chaotically for 1869 periods before it settles on its stable
#: P-1 orbit: a chaotic transient no test of the record can tell from chaos (docs/model.md §5.8).
#: 5000 covers it 2.7 times over, at about 0.1 s of core time.
RESPONSE_TRANSIENT = 5000


def response_periods(revolution_period: int) -> int:
    """The default record of a response: RESPONSE_PERIODS mesh periods, and with teeth that
    differ (the section once per revolution of R mesh periods) enough revolutions to be judged."""
    return max(RESPONSE_PERIODS, SETTLE_MIN_POINTS * int(revolution_period))


OMEGA_MIN, OMEGA_MAX = _core.OMEGA_RANGE

#: Every classification of a motion (sweeps, maps; responses with RESPONSE_TRANSIENT) runs with
#: these unless told otherwise: mesh periods discarded, recorded, and of the Lyapunov estimate.
CLASSIFICATION = {"transient": 500, "record": 200, "lyapunov_periods": 200}

#: What to do about a motion whose record's two halves disagree (settled = 0: its class is a guess).
NOT_SETTLED_HINT = "their records' halves disagree: a longer --transient"
#: What to do about a motion whose settledness the record cannot tell (settled = −1): mostly
#: aperiodic records without a Lyapunov exponent, which a chaotic transient resembles in every
#: test of the record (docs/model.md §5.8).
UNKNOWN_SETTLED_HINT = (
    "aperiodic without a Lyapunov exponent (a chaotic transient looks the same): --lyapunov N"
)

#: Defaults of a frequency response (geardyn.analysis.frequency): the Ω grid (wide enough for the
#: superharmonic resonances near Ω = 1/3 and 1/2, fine enough to resolve them), mesh periods
#: discarded (each value starts from the last one's state, so fewer than a classification's)
#: and recorded per value, and no Lyapunov exponent (the curves do not need it; aperiodic values
#: stay "aperiodic").
FREQUENCY_DEFAULTS = {"omega": "0.2:1.6:281", "transient": 300, "record": 100, "lyapunov_periods": 0}

#: Defaults of a damage study (`geardyn damage`): Ω (where the healthy chen2026 pair runs a P-1
#: orbit in contact), repeat periods of the damaged mesh (revolutions of the damaged gear)
#: discarded per case (each starts from the last one's state) and recorded (8: the fewest
#: section points, one per revolution, whose halves the settledness check compares), samples
#: per mesh period, and the share of the face width a spall takes (it starts at the pitch point).
DAMAGE_DEFAULTS = {"omega": 0.9, "transient": 20, "revolutions": 8, "samples": 64, "spall_width": 0.5}

#: The memory a request may take, as a share of the memory available when it starts;
#: `GEARDYN_MEMORY_LIMIT` (bytes, or with a suffix K, M, G) overrides it.
MEMORY_SHARE = 0.5
#: Copies of the core's output a dataset holds while it is built (SI scaling, xarray).
DATASET_COPIES = 3


def motion_name(code: int, section: str = "") -> str:
    """'P-n' for n ≥ 1 (followed by `section`, the unit n counts when it is not the mesh period,
    see `section_unit`), else the core's name of the code (quasi-periodic, chaotic, …)."""
    code = int(code)
    return f"P-{code}{section}" if code >= 1 else MOTION_NAMES.get(code, "unresolved")


def section_unit(strobe_every: int, revolution_period: int) -> str:
    """What a period of the stroboscopic section is, as `motion_name` appends it: nothing for one
    mesh period, " (revolution)" for the revolution of R > 1 mesh periods, else the count."""
    if strobe_every == 1:
        return ""
    if strobe_every == revolution_period:
        return " (revolution)"
    return f" ({strobe_every} mesh periods)"


def solver(method=None, rtol=None, atol=None, steps_per_period=None, max_steps_per_period=None) -> Solver:
    """A core Solver from the arguments given (None: the core's default)."""
    given = {
        "method": method,
        "rtol": rtol,
        "atol": atol,
        "steps_per_period": steps_per_period,
        "max_steps_per_period": max_steps_per_period,
    }
    return Solver(**{k: v for k, v in given.items() if v is not None})


def _outside_range(name: str, shown: str) -> ValueError:
    return ValueError(
        f"{name} = {shown} is outside [{OMEGA_MIN:g}, {OMEGA_MAX:g}]: below {OMEGA_MIN:g} a mesh "
        "period spans more than 1000 natural periods (quasi-static, and too many steps per "
        f"period); above {OMEGA_MAX:g} the mesh acts only through its mean"
    )


def check_omega(omega, name: str = "omega") -> float:
    """Ω as a float inside the core's range, else a ValueError naming the range and why."""
    if isinstance(omega, bool) or not isinstance(omega, int | float) or not math.isfinite(omega):
        raise ValueError(f"{name} must be a finite number, got {omega!r}")
    if not OMEGA_MIN <= omega <= OMEGA_MAX:
        raise _outside_range(name, f"{omega:g}")
    return float(omega)


def check_omegas(values, name: str = "omega"):
    """A non-empty 1-D array of Ω values, each inside the core's range (see `check_omega`)."""
    import numpy as np

    try:
        v = np.atleast_1d(np.asarray(values, dtype=float))
    except (TypeError, ValueError):
        raise ValueError(f"{name}: values must be numbers, got {values!r}") from None
    if v.ndim != 1 or v.size == 0 or not np.all(np.isfinite(v)):
        raise ValueError(f"{name} must be a non-empty 1-D array of finite values")
    bad = v[(v < OMEGA_MIN) | (v > OMEGA_MAX)]
    if bad.size:
        raise _outside_range(name, f"{bad[0]:g}")
    return v


def _parse_bytes(text: str) -> int:
    units = {"K": 1 << 10, "M": 1 << 20, "G": 1 << 30, "T": 1 << 40}
    t = text.strip().upper().removesuffix("B")
    try:
        if t and t[-1] in units:
            return int(float(t[:-1]) * units[t[-1]])
        return int(float(t))
    except ValueError:
        raise ValueError(f"GEARDYN_MEMORY_LIMIT must be a number of bytes (e.g. 8G), got {text!r}") from None


def memory_limit() -> tuple[int | None, str]:
    """Bytes a request may use, and where that limit comes from: GEARDYN_MEMORY_LIMIT, else
    half the available memory (None if the OS does not say)."""
    env = os.environ.get("GEARDYN_MEMORY_LIMIT")
    if env:
        return _parse_bytes(env), f"GEARDYN_MEMORY_LIMIT = {env}"
    available = _core.available_memory()
    source = "half the available memory; set GEARDYN_MEMORY_LIMIT to change it"
    return (None if available is None else int(MEMORY_SHARE * available)), source


def response_memory(run: Run, n_state: int) -> int:
    """Bytes a response holds while its dataset is built: DATASET_COPIES of the core's output
    (`Run.output_bytes`: its samples, section points and events). The one estimate of a
    response's memory: `check_memory` refuses with it (the API), `geardyn.jobs.sizing` states
    it and refuses with it (the CLI)."""
    return DATASET_COPIES * run.output_bytes(n_state)


def check_memory(run: Run, n_state: int, what: str, limit: int | None = None) -> None:
    """Refuse a run whose results would not fit: MemoryError with the estimate, before any work."""
    limit, source = memory_limit() if limit is None else (limit, "memory_limit")
    need = response_memory(run, n_state)
    if limit is not None and need > limit:
        raise MemoryError(
            f"{what} would need about {need / 1e9:.3g} GB for its results "
            f"({run.periods} periods × {run.samples_per_period} samples), more than the limit of "
            f"{limit / 1e9:.3g} GB ({source}): record fewer periods or samples"
        )


def plain(obj):
    """Plain Python values of a core option object (nested dicts), for JSON and fingerprints."""
    if hasattr(obj, "as_dict"):
        return {k: plain(v) for k, v in obj.as_dict().items()}
    if isinstance(obj, dict):
        return {k: plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [plain(v) for v in obj]
    return obj
