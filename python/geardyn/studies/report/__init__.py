"""`geardyn paper`: re-do every analysis of the paper and put our figures and numbers beside
its own, with every assumption visible. Writes report/index.html (self-contained: figures
embedded), report/README.md (figures beside it), report/data/ (NetCDF/CSV behind every figure)
and report/figures/.

The paper's numbers appear only where they belong: for a chen2026 preset
(`reference.is_paper_config`) or on request (`compare_paper=True`, `--compare-paper`). Any
other configuration gets the same analyses, titled by its name, compared with nothing.

The modules, in the order a report runs them: `plan` (resolution, Ω window), `basis` (the
stiffness models and bases), `tables`, `stiffness`, `bifurcation`, `responses`,
`disengagement`, `findings` (the parts, each writing into a `document.Report`), `markdown` and
`page` (README.md and index.html, `interactive` for the pan-and-zoom diagram), `assembly`
(`build`, `build_both`). This package re-exports what the CLI and the tests use.
"""

from geardyn.studies.report.assembly import build, build_both
from geardyn.studies.report.basis import PAPER_STIFFNESS_DIR, PAPER_STIFFNESS_PRESET, models_of, system_of
from geardyn.studies.report.bifurcation import compare_intervals
from geardyn.studies.report.document import Report
from geardyn.studies.report.findings import rk4_text
from geardyn.studies.report.interactive import interactive_points
from geardyn.studies.report.markdown import heading_and_intro
from geardyn.studies.report.plan import Resolution, check_window_request, report_estimate, window_range
from geardyn.studies.report.tables import USED_TABLES, parameter_rows, table1

__all__ = [
    "PAPER_STIFFNESS_DIR",
    "PAPER_STIFFNESS_PRESET",
    "USED_TABLES",
    "Report",
    "Resolution",
    "build",
    "build_both",
    "check_window_request",
    "compare_intervals",
    "heading_and_intro",
    "interactive_points",
    "models_of",
    "parameter_rows",
    "report_estimate",
    "rk4_text",
    "system_of",
    "table1",
    "window_range",
]
