"""`geardyn calibrate`: search the values the paper does not print for those that best
reproduce what it reports (`geardyn/data/paper_reported_results.md`). Two objectives:

**route** (the default; docs/calibration.md): the paper's route by continuation
(`geardyn.analysis.route`): the P-1 orbit followed from Ω = 0.95 upwards, its period doublings and folds
located to 1e-6 in Ω, the P-2 branch switched to and its doubling located, then P-4 and P-8;
each bifurcation scored by its distance to the paper's interval (ROUTE_TARGETS, in units of the
acceptance tolerance ROUTE_TOL; a missing one as found at Ω = 1.0 plus MISSING), plus the
disengagement targets from short runs on the located branches. Unknowns (`route_unknowns`): T1,
a two-harmonic transmission error (amplitude, second-harmonic ratio and phase), ζ_m, I1 and I2
within the blanks' bounds (`inertia_bounds`). Search: seeded differential evolution (scipy),
resumable from its evaluation log (`search_route`).

**sweep** (the chen2026-chord preset's record): the motion classes of a fast brute-force up-sweep of
Ω over [0.95, 1.0] scored against the paper's sequence,

    J = (1 − S) + (|d_P1 − 0.168| + |d_P2 − 0.585| + |d_chaos − 0.681|) / 3

S is the agreement of the motion class with the paper's sequence, each of the paper's nine
intervals weighing the same (within an interval, the mean over its Ω points of 1 for a class the
paper reports there, 0.5 for the other kind of aperiodic motion, 0.25 for a periodic motion of
another period, 0 otherwise); d_P1, d_P2 the disengagement ratios at Ω = 0.950 and 0.967 (the
paper's P-1 and P-2 examples), d_chaos the mean over the paper's chaotic range. Unknowns
(log-uniform ranges, UNKNOWNS): T1, the TE amplitude e, ζ_m, and the inertias through a common
radius-of-gyration factor f (I_i = f m_i R_i²). The search is a seeded Latin hypercube followed
by a seeded evolution strategy around the best points (`calibrate`).

Both are deterministic for a given seed and budget and resume from their evaluation log. The
backlash b is not an unknown: the dimensionless system depends on W/(k̄b) and e/b only, back
contact or not. E, ν and the bores fix k̄; they are kept at the documented defaults.

The modules: `candidates` (the unknowns, the candidate system, the unit cube), `sweep_scoring` and
`route_scoring` (the two objectives), `log` (the evaluation log a rerun resumes from), `search`
(`calibrate`, `search_route`), `landscape` (J around a point), `record` (the [calibration] record
written into a preset). This package re-exports what the CLI and the tests use.
"""

from geardyn.config.calibration import CalibrationRecord
from geardyn.io.paper import FOLD_TARGET, PAPER_SEQUENCE, ROUTE_TARGETS, TARGETS
from geardyn.model.system import GearBearingSystem
from geardyn.studies.calibrate.candidates import (
    SHAFT_LENGTH,
    STEEL_DENSITY,
    UNKNOWNS,
    WIDE_BOUNDS,
    apply,
    from_unit,
    inertia_bounds,
    route_params,
    route_unknowns,
    te_harmonics,
    to_unit,
)
from geardyn.studies.calibrate.landscape import route_influence, route_map
from geardyn.studies.calibrate.log import BEST_FILE, claim_log, log_records, logged_evaluations, search_of
from geardyn.studies.calibrate.record import (
    CALIBRATED,
    record_lines,
    system_values,
    target_warnings,
    write_preset,
)
from geardyn.studies.calibrate.route_scoring import (
    CHAOS_OMEGAS,
    DEFAULT_ROUTE,
    DISENGAGEMENT_TOL,
    MISSING,
    ROUTE_BRANCH,
    ROUTE_RANGE,
    ROUTE_TOL,
    RouteSettings,
    _start_state,
    route_disengagement,
    route_located,
    route_notes,
    route_objective,
    route_points,
    route_settings_of,
    route_terms,
    stability_margins,
)
from geardyn.studies.calibrate.search import calibrate, route_evaluations, search_estimate, search_route
from geardyn.studies.calibrate.sweep_scoring import (
    DEFAULT_SETTINGS,
    SPECTRAL_QP_FRACTION,
    Settings,
    agreement,
    objective,
    paper_classes,
    scored_class,
)

__all__ = [
    "BEST_FILE",
    "FOLD_TARGET",
    "PAPER_SEQUENCE",
    "ROUTE_TARGETS",
    "TARGETS",
    "CALIBRATED",
    "CHAOS_OMEGAS",
    "CalibrationRecord",
    "DEFAULT_ROUTE",
    "DEFAULT_SETTINGS",
    "DISENGAGEMENT_TOL",
    "GearBearingSystem",
    "MISSING",
    "ROUTE_BRANCH",
    "ROUTE_RANGE",
    "ROUTE_TOL",
    "RouteSettings",
    "SHAFT_LENGTH",
    "SPECTRAL_QP_FRACTION",
    "STEEL_DENSITY",
    "Settings",
    "UNKNOWNS",
    "WIDE_BOUNDS",
    "_start_state",
    "agreement",
    "apply",
    "calibrate",
    "claim_log",
    "from_unit",
    "inertia_bounds",
    "log_records",
    "logged_evaluations",
    "objective",
    "paper_classes",
    "record_lines",
    "route_disengagement",
    "route_evaluations",
    "route_influence",
    "route_located",
    "route_map",
    "route_notes",
    "route_objective",
    "route_params",
    "route_points",
    "route_settings_of",
    "route_terms",
    "route_unknowns",
    "scored_class",
    "search_estimate",
    "search_of",
    "search_route",
    "stability_margins",
    "system_values",
    "target_warnings",
    "te_harmonics",
    "to_unit",
    "write_preset",
]
