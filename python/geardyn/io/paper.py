"""The numbers the paper reports (copied from the paper into geardyn/data/), for comparison."""

from __future__ import annotations

import csv
from functools import cache
from pathlib import Path

DATA = Path(__file__).parents[1] / "data"


@cache
def paper_fourier_coefficients() -> dict:
    """The paper's Table 2: {'w': …, 'a': {i: a_i}, 'b': {i: b_i}} (θ = pinion angle, rad)."""
    path = DATA / "paper_table2_fttvms.csv"
    a, b, w = {}, {}, None
    with path.open() as fh:
        lines = [ln for ln in fh if not ln.startswith("#") or "w =" in ln]
    for ln in lines:
        if ln.startswith("#") and "w =" in ln:
            w = float(ln.split("w =")[1].split()[0].rstrip(";"))
    for row in csv.DictReader(ln for ln in lines if not ln.startswith("#")):
        i = int(row["i"])
        a[i] = float(row["a_i"])
        if row["b_i"]:
            b[i] = float(row["b_i"])
    return {"w": w, "a": a, "b": b}


def paper_reported_results() -> str:
    """The comparison table of everything the paper reports (Markdown)."""
    return (DATA / "paper_reported_results.md").read_text()


#: The preset that is the paper's Table 1 (plus our documented assumptions).
PAPER_PRESET = "chen2026"


@cache
def _paper_preset() -> dict:
    from geardyn.io.presets import load_config, preset_path

    return load_config(preset_path(PAPER_PRESET))


def paper_mu() -> float:
    """The paper's coefficient of friction (Sect. 3.1), as its preset holds it."""
    return float(_paper_preset()["stiffness"]["mu"])


def is_paper_config(config: dict) -> bool:
    """Whether results of `config` may be put beside the paper's: its [meta].name starts with
    "chen2026" (the paper's preset or a variant of it) and its [pair] (geometry and material,
    the paper's Table 1) equals the chen2026 preset's. [system] may differ (calibration and
    sensitivity studies vary it); any other config is compared with nothing."""
    name = str(config.get("meta", {}).get("name", ""))
    return name.startswith(PAPER_PRESET) and config.get("pair") == _paper_preset()["pair"]


#: The paper's motion sequence over Ω (Sect. 3.2, Fig. 6a): (start, end, accepted classes).
PAPER_SEQUENCE = [
    (0.950, 0.956, {"P-1"}),
    (0.956, 0.965, {"P-1", "P-2"}),  # "period doubling and inverse period doubling"
    (0.965, 0.969, {"P-2"}),
    (0.969, 0.972, {"P-2", "P-4"}),  # P-2 → P-4 inside this interval
    (0.972, 0.976, {"P-4", "P-8"}),  # P-4 → P-8
    (0.976, 0.979, {"quasi-periodic"}),
    (0.979, 0.986, {"chaotic"}),
    (0.986, 0.989, {"P-4"}),
    (0.989, 1.0001, {"chaotic"}),
]
TARGETS = {"d_p1": (0.950, 0.168), "d_p2": (0.967, 0.585), "d_chaos": (None, 0.681)}
#: The paper's P-2 → P-4 point per stiffness model (Fig. 6): DTVMS's in (0.969, 0.972), compared
#: at its middle; FTTVMS's printed, the route shifted up by their difference.
PD_P2 = {"dtvms": 0.9705, "fttvms": 0.974}

#: The paper's DTVMS bifurcations (Sect. 3.2) as the route objective scores them: name → (Ω
#: interval, what it is). A located point inside its interval scores 0.
ROUTE_TARGETS = {
    "p1_start": ((0.950, 0.956), "Ω from which the P-1 orbit is stable"),
    "pd_p1": ((0.956, 0.965), "Ω of the first period doubling of the P-1 orbit"),
    "p2_onset": ((0.956, 0.965), "Ω of the doubling after which P-1 stays unstable (P-2 is born there)"),
    "pd_p2": ((0.969, 0.972), "Ω of P-2 → P-4, the P-2 orbit's period doubling"),
    "pd_p4": ((0.972, 0.976), "Ω of P-4 → P-8, the P-4 orbit's period doubling"),
    "p8_end": ((0.972, 0.979), "Ω where the P-8 orbit loses stability (quasi-periodic, then chaos)"),
}
#: The fold inside the P-1 motion that the paper names as the cause of its disengagement jump
#: (16.8 % at Ω = 0.950 to 58.5 % at 0.967: "the saddle junction forks of the system during the
#: P-1 movement", Sect. 3.2), before P-2 takes over at 0.965: scored only when asked for.
FOLD_TARGET = {
    "p1_fold": ((0.950, 0.965), "Ω of the first fold of the P-1 orbit (a saddle-node), before P-2"),
}
