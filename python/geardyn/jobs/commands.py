"""The jobs behind the CLI subcommands: compute, write data and figures, return a summary.

Each job takes a resolved config (see geardyn.config) and an output directory and returns a
JSON-able dict whose keys are snake_case quantity names, SI units unless the key says otherwise.
The CLI prints that dict for --json; the paper report calls the same jobs.

The jobs live in one module per kind (stiffness, response, orbits, sweeps, damage; what they
share in common); this module gathers the names the CLI, the report and the tests call as
`jobs.<name>`.
"""

from geardyn.jobs.common import system_of
from geardyn.jobs.damage import (
    DAMAGE_CASE_VARIABLES,
    DAMAGE_FIELD_OPTIONS,
    DAMAGE_SEVERITIES,
    damage,
    damage_cases,
    damage_fields,
    damage_figures,
    damage_option,
    damage_summary,
    damage_table,
    damaged_gear_teeth,
)
from geardyn.jobs.orbits import continuation, orbit, settled_guess
from geardyn.jobs.response import (
    RESPONSE_SIGNAL,
    SPECTRUM_VARIABLES,
    STROBE_WINDOW,
    check_response_counts,
    disengagement,
    distinct_points,
    motion_lines,
    motion_summary,
    ratio_text,
    record_ratios,
    response,
    response_figures,
    response_summary,
    settled_part_line,
    skipped_lines,
    write_response_tables,
)
from geardyn.jobs.stiffness import (
    FIG4_MU,
    coefficient_table,
    markdown_table,
    paper_table2,
    tvms,
    tvms_figure_names,
)
from geardyn.jobs.sweeps import (
    SWEEP_NOTES,
    bifurcation,
    chain_line,
    frequency_response,
    stiffness_models,
    sweep_notes,
)

__all__ = [
    "DAMAGE_CASE_VARIABLES",
    "DAMAGE_FIELD_OPTIONS",
    "DAMAGE_SEVERITIES",
    "FIG4_MU",
    "RESPONSE_SIGNAL",
    "SPECTRUM_VARIABLES",
    "STROBE_WINDOW",
    "SWEEP_NOTES",
    "settled_guess",
    "bifurcation",
    "chain_line",
    "check_response_counts",
    "coefficient_table",
    "continuation",
    "damage",
    "damage_cases",
    "damage_fields",
    "damage_figures",
    "damage_option",
    "damage_summary",
    "damage_table",
    "damaged_gear_teeth",
    "disengagement",
    "distinct_points",
    "frequency_response",
    "markdown_table",
    "motion_lines",
    "motion_summary",
    "orbit",
    "paper_table2",
    "ratio_text",
    "record_ratios",
    "response",
    "response_figures",
    "response_summary",
    "settled_part_line",
    "skipped_lines",
    "stiffness_models",
    "sweep_notes",
    "system_of",
    "tvms",
    "tvms_figure_names",
    "write_response_tables",
]
