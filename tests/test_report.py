"""`geardyn paper --quick`: the report's files exist, its tables parse, the numbers in the HTML
are the numbers in the data files, the paper is compared only where it belongs, and the page
reads well in a real browser (headless Chromium)."""

import csv
import html
import io
import json
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from geardyn.analysis.intervals import Interval, hysteresis_bands, run_option
from geardyn.cli.main import app
from geardyn.config import preset_path, resolve
from geardyn.io.datasets import read_netcdf
from geardyn.io.paper import is_paper_config, paper_reported_results
from geardyn.studies.report.route import LABELS as REPORT_ROUTE_LABELS
from tests import chromium
from tests.test_docs import outside_citations

GEARDYN = Path(sys.executable).with_name("geardyn")
MAX_PARAGRAPH = 1500  # characters

# an own gear pair, not the paper's (z 25/31, m 3 mm, x +0.2/−0.1); no [meta]: named by its file
OWN_PAIR = """
[pair]
module = 0.003
pressure_angle_deg = 20.0
face_width = 0.027
youngs_modulus = 2.06e11
poisson_ratio = 0.3

[pair.pinion]
z = 25
profile_shift = 0.2
bore_radius = 0.015

[pair.gear]
z = 31
profile_shift = -0.1
bore_radius = 0.02

[stiffness]
mu = 0.08

[system]
mass_pinion = 0.9
mass_gear = 1.4
bearing_stiffness_pinion = 3.5e8
bearing_stiffness_gear = 3.5e8
bearing_damping_pinion = 1.9e3
bearing_damping_gear = 2.06e3
half_backlash = 1.0e-5
load_torque = 5.0
te_amplitude = 1.0e-6
mesh_damping_ratio = 0.02
"""


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    """The chen2026 report, built once for the module (every test below reads it)."""
    out = tmp_path_factory.mktemp("report")
    r = CliRunner().invoke(app, ["paper", "--quick", "--out", str(out), "--json", "--threads", "2"])
    assert r.exit_code == 0, r.output
    return out


def _paper_cli(tmp_path_factory, name, *args):
    """`geardyn paper --quick` on the own pair, the real executable in a subprocess."""
    folder = tmp_path_factory.mktemp(name)
    config = folder / "mypair.toml"
    config.write_text(OWN_PAIR)
    out = folder / "report"
    cmd = [str(GEARDYN), "paper", "--quick", "--config", str(config), "--out", str(out), "--threads", "2"]
    r = subprocess.run([*cmd, *args], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    (folder / "stdout.txt").write_text(r.stdout)  # the console log, beside the report
    return out


@pytest.fixture(scope="module")
def own_report(tmp_path_factory):
    return _paper_cli(tmp_path_factory, "own")


@pytest.fixture(scope="module")
def forced_report(tmp_path_factory):
    return _paper_cli(tmp_path_factory, "forced", "--compare-paper")


def test_files_exist(report):
    for name in (
        "index.html",
        "README.md",
        "data/paper_vs_geardyn.csv",
        "data/bifurcation_dtvms.nc",
        "data/bifurcation_fttvms.nc",
        "data/disengagement_by_state.csv",
        "data/tvms/tvms.nc",
        "data/config_used.json",
        "figures/fig6_bifurcation.png",
        "figures/fig7_phase_0992.png",
        "figures/fig8_mesh_force_0992.png",
        "figures/fig9_phase_spectrum.png",
        "figures/fig10_phase_poincare.png",
        "figures/fig11_disengagement.png",
        "figures/finding_rk4.png",
        "figures/finding_continuation.png",
    ):
        assert (report / name).stat().st_size > 0, name


def _html_tables(text):
    tables = []
    for t in re.findall(r"<table>(.*?)</table>", text, re.S):
        rows = [
            [html.unescape(re.sub("<.*?>", "", c)) for c in re.findall(r"<t[hd]>(.*?)</t[hd]>", r)]
            for r in re.findall(r"<tr>(.*?)</tr>", t)
        ]
        tables.append(rows)
    return tables


def test_report_names_what_it_follows_and_cites_nothing_outside_the_repository(report):
    md = (report / "README.md").read_text()  # index.html is rendered from the same Markdown
    assert "docs/model.md §6" in md
    assert outside_citations(md) == []


def test_comparison_table_is_complete_and_equals_the_data(report):
    text = (report / "index.html").read_text()
    assert "data:image/png;base64," in text  # self-contained
    with (report / "data" / "paper_vs_geardyn.csv").open() as fh:
        data = list(csv.reader(fh))
    table = next(t for t in _html_tables(text) if t[0][:3] == ["quantity", "paper", "geardyn"])
    assert table == data  # the numbers in the HTML are the data file's
    # every row of paper_reported_results.md has its counterpart
    quantities = " | ".join(r[0] for r in data[1:]).lower()
    for key in (
        "contact ratio",
        "a0",
        "fitted fundamental",
        "period doubling",
        "period-2",
        "p-2 → p-4",
        "p-4 → p-8",
        "quasi-periodic range",
        "p-4 window",
        "ω = 0.992",
        "ω = 0.950",
        "ω = 0.967",
        "ω = 0.971",
        "ω = 0.973",
        "ω = 0.981",
        "disengagement ratio, p-1",
        "disengagement ratio, p-2",
        "disengagement ratio, p-4",
        "disengagement ratio, p-8",
        "disengagement ratio, quasi-periodic",
        "disengagement ratio, chaotic",
        "aperiodic statistics",
        "fttvms: p-2 → p-4",
        "fttvms: quasi-periodic",
        "fttvms: p-4 window",
    ):
        assert key in quantities, key
    assert len(paper_reported_results().splitlines()) > 10


def test_disengagement_table_matches_csv(report):
    text = (report / "index.html").read_text()
    with (report / "data" / "disengagement_by_state.csv").open() as fh:
        rows = list(csv.reader(fh))[1:]
    table = next(t for t in _html_tables(text) if t[0][:2] == ["state", "paper [%]"])
    for html_row, row in zip(table[1:], rows):
        assert html_row[0] == row[0]
        if row[2]:
            assert float(html_row[2]) == pytest.approx(float(row[2]), rel=1e-5)


def test_every_attractor_at_the_papers_states_with_the_closest_marked(report):
    """Both stiffness bases: per state found in the diagram, every attractor of its basin map with
    its share, one of them marked closest to the paper's ratio — the nearest, by the table's own
    numbers — and the P-1 branch's continuation said (a fold or none)."""
    for part in (report, *sorted(p for p in report.iterdir() if p.is_dir() and (p / "data").is_dir())):
        with (part / "data" / "attractors_by_state.csv").open() as fh:
            rows = list(csv.DictReader(fh))
        assert rows, part
        for state in {r["state"] for r in rows}:
            mine = [r for r in rows if r["state"] == state]
            assert sum(float(r["basin_percent"]) for r in mine) <= 100 + 1e-9
            marked = [r for r in mine if r["closest"] == "closest"]
            assert len(marked) == 1
            gap = [abs(float(r["geardyn_percent"]) - float(r["paper_percent"])) for r in mine]
            assert abs(float(marked[0]["geardyn_percent"]) - float(marked[0]["paper_percent"])) == min(gap)
        text = (part / "README.md").read_text()
        assert "Every coexisting attractor" in text and ("no fold" in text or "a fold" in text)


# -- the paper only where it belongs ----------------------------------------------------------
def test_the_papers_config_is_recognised():
    paper = resolve("chen2026")
    assert is_paper_config(paper)
    assert is_paper_config(resolve("chen2026", sets=["system.load_torque=25"]))  # a study of the system
    assert not is_paper_config(resolve("chen2026", sets=["pair.pinion.z=25"]))  # another pair
    assert not is_paper_config(resolve("chen2026", sets=["meta.name=mine"]))  # named otherwise
    assert not is_paper_config({k: v for k, v in paper.items() if k != "meta"})


def _csv_header(path):
    with path.open() as fh:
        return next(csv.reader(fh))


def test_the_paper_preset_is_compared_with_the_paper(report):
    md = (report / "README.md").read_text()
    assert md.startswith("# geardyn: Chen et al., Mech. Sci. 17, 183 (2026), reproduced")
    assert "## Paper vs geardyn" in md and "Table 2, ours beside the paper's" in md
    assert "paper_a_i" in _csv_header(report / "data" / "tvms" / "fourier_table.csv")
    assert _csv_header(report / "data" / "disengagement_by_state.csv")[1] == "paper_percent"
    table1 = next(t for t in _html_tables((report / "index.html").read_text()) if t[0][0] == "parameter")
    assert {"paper", "assumed", "calibrated", "default"} <= {row[3] for row in table1[1:]}


def test_another_config_is_titled_by_it_and_compared_with_nothing(own_report):
    md = (own_report / "README.md").read_text()
    title, intro, rest = md.split("\n\n", 2)
    assert title == "# geardyn report: mypair"  # the config's file name ([meta].name absent)
    assert "not a chen2026 preset" in intro and "--compare-paper" in intro
    assert "paper" not in rest.lower()  # no paper column, value, line or caption anywhere else
    assert "chen2026" not in rest
    assert not (own_report / "data" / "paper_vs_geardyn.csv").exists()
    assert not any("paper" in h for h in _csv_header(own_report / "data" / "tvms" / "fourier_table.csv"))
    assert _csv_header(own_report / "data" / "disengagement_by_state.csv")[1] == "geardyn_percent"
    table1 = next(t for t in _html_tables((own_report / "index.html").read_text()) if t[0][0] == "parameter")
    assert {row[3] for row in table1[1:]} == {"config", "default"}
    assert "μ = 0, 0.08;" in md  # the friction figure at the config's μ, not the paper's four


def test_another_pair_gets_its_own_speed_range_states_and_names(own_report):
    """Not the paper's window, states, figure names or Table 1: the pair's own window (where its
    up sweep enters the impacting band of its primary resonance), one response per motion class
    its diagram shows, files and headings named by content, captions numbered in order."""
    md = (own_report / "README.md").read_text()
    log = (own_report.parent / "stdout.txt").read_text()
    files = [p.relative_to(own_report).as_posix() for p in own_report.rglob("*") if p.is_file()]
    assert not [f for f in files if re.search(r"(^|/)fig\d", f)]  # fig4_… to fig11_…
    headings = [line for line in md.splitlines() if line.startswith("#")]
    assert not [h for h in headings if re.search(r"Fig\.|Figs\.|Table \d", h)]
    assert "table 1" not in (md + log).lower() and "Table 2" not in md
    captions = [int(n) for n in re.findall(r"^\*Figure (\d+)\.", md, re.M)]
    assert captions == list(range(1, len(captions) + 1)) and len(captions) >= 8
    # the window: stated, the diagrams', not the paper's, and straddling the entry into contact loss
    stated = re.search(r"^Ω from ([\d.]+) to ([\d.]+): (.*)$", md, re.M)
    bif = read_netcdf(own_report / "data" / "bifurcation_dtvms.nc")
    omega = bif.omega.values
    assert (float(stated[1]), float(stated[2])) == pytest.approx((omega.min(), omega.max()), abs=5e-4)
    assert "primary resonance" in stated[3] and abs(omega.min() - 0.95) > 0.01
    coarse = read_netcdf(own_report / "data" / "frequency_response_coarse.nc").sel(direction="up")
    inside = (coarse.omega >= omega.min()) & (coarse.omega <= omega.max())
    ratio = coarse.disengagement_ratio.values
    half = ratio.max() / 2
    assert (
        ratio[inside.values][0] < half <= ratio[inside.values][-1]
    )  # below half at the start, above at the end
    assert np.all(ratio[(coarse.omega > omega.max()).values][:5] >= half)  # and it stays in the band above
    # one response per motion class of the up sweep, named by it
    classes = {
        row[0] for row in csv.reader(io.StringIO((own_report / "data" / "intervals_dtvms.csv").read_text()))
    }
    classes.discard("motion")
    shown = {
        f.removeprefix("figures/response_").removesuffix(".png") for f in files if "figures/response_" in f
    }
    assert shown == {c.replace(" ", "_") for c in classes} and shown
    assert all(f"### {c}, Ω = " in md for c in classes)


def test_omega_is_refused_for_a_report_compared_with_the_paper(tmp_path):
    out = tmp_path / "report"
    cmd = [sys.executable, "-m", "geardyn", "paper", "--quick", "--omega", "0.9:1.0:11", "--out", str(out)]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "--omega" in r.stderr and "0.95–1" in r.stderr
    assert not out.exists()


@pytest.mark.parametrize("omega", ["0.001:0.01:3", "0.5,1000"])
def test_omega_outside_what_a_report_can_analyse_is_refused_up_front(omega, tmp_path):
    """Ω at the core's ends passed the range check, ran the whole report and failed in its last
    part (the continuation's derivative at Ω = 0.0009999), leaving folders behind: refused at
    once, the option, the unit and the range named, no --out."""
    config = tmp_path / "mypair.toml"
    config.write_text(OWN_PAIR)
    out = tmp_path / "a" / "report"
    cmd = [str(GEARDYN), "paper", "--quick", "--config", str(config), "--omega", omega, "--out", str(out)]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert "--omega" in r.stderr and "dimensionless" in r.stderr and "[0.002, 999.999]" in r.stderr, r.stderr
    assert not (tmp_path / "a").exists()


def test_the_window_a_report_can_analyse_reaches_within_a_step_of_the_cores_range():
    from geardyn.config import resolve
    from geardyn.studies.report import check_window_request, window_range

    lo, hi = window_range()
    config = resolve("ks1991")
    assert list(check_window_request(config, False, [lo, hi])) == [lo, hi]
    with pytest.raises(ValueError, match="--omega"):
        check_window_request(config, False, [lo / 2, hi])


def test_the_continuation_stays_in_the_window(tmp_path):
    """The branch of another config's report is followed over its window (ks1991: P-1 from Ω =
    0.6), not on up to the paper's Ω = 1."""
    out = tmp_path / "report"
    cmd = [str(GEARDYN), "paper", "--quick", "--preset", "ks1991", "--omega", "0.6:0.7:11", "--out", str(out)]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    omega = read_netcdf(out / "data" / "bifurcation_dtvms.nc").omega.values
    branches = sorted((out / "data").glob("branch_*.nc"))
    assert branches
    for f in branches:
        w = read_netcdf(f).omega.values
        assert omega.min() - 1e-9 <= w.min() and w.max() <= omega.max() + 1e-9, (f.name, w.min(), w.max())


def test_compare_paper_puts_the_paper_beside_another_config(forced_report):
    md = (forced_report / "README.md").read_text()
    assert md.startswith("# geardyn: Chen et al.")
    assert "on request (`--compare-paper`): `mypair` is not a chen2026 preset" in md
    assert "## Paper vs geardyn" in md and (forced_report / "data" / "paper_vs_geardyn.csv").exists()


def _csv_rows(path):
    with path.open() as fh:
        return list(csv.DictReader(fh))


def test_the_report_shows_both_stiffness_bases(report):
    """`geardyn paper` on the chen2026 preset: our stiffness on the main page, the paper's own
    (chen2026-paper-stiffness: DTVMS = its pair table, FTTVMS = Table 2 as printed) in its own
    part, and the paper beside both in one table made of the two parts' comparison rows."""
    md, part = (report / "README.md").read_text(), report / "paper-stiffness"
    sub = (part / "README.md").read_text()
    assert "## Two stiffness bases" in md and "[its own part](paper-stiffness/README.md)" in md
    assert sub.startswith("# geardyn: Chen et al.") and "configuration `chen2026-paper-stiffness`" in sub
    assert "Here DTVMS is the configuration's `pair_table`" in sub and "is `fttvms_free`" in sub
    assert "Here DTVMS" not in md
    ours = {r["quantity"]: r for r in _csv_rows(report / "data" / "paper_vs_geardyn.csv")}
    theirs = {r["quantity"]: r for r in _csv_rows(part / "data" / "paper_vs_geardyn.csv")}
    both = _csv_rows(report / "data" / "paper_vs_both_bases.csv")
    assert len(both) >= 15
    for row in both:
        assert row["our stiffness"] == ours[row["quantity"]]["geardyn"]
        assert row["paper's stiffness"] == theirs[row["quantity"]]["geardyn"]
    a0 = next(r for r in both if r["quantity"].startswith("mean TVMS a0"))
    assert float(a0["paper's stiffness"]) == pytest.approx(float(a0["paper"]), rel=1e-3)  # Table 2's own
    assert '<a href="paper-stiffness/index.html">' in (report / "index.html").read_text()


def test_a_changed_pair_under_the_papers_name_says_so():
    from geardyn.studies.report import heading_and_intro

    heading, intro = heading_and_intro(False, False, "chen2026", quick=True)
    assert heading == "# geardyn report: chen2026" and "its [pair] is not the paper's" in intro


# -- numbers from the run, structure ----------------------------------------------------------
def test_rk4_finding_states_the_runs_own_step_count(report):
    rk4 = read_netcdf(report / "data" / "bifurcation_dtvms_rk4.nc")
    steps = run_option(rk4, "steps_per_period")
    md = (report / "README.md").read_text()
    assert re.findall(r"here (\d+) steps per mesh period", md) == [str(steps)]


def test_rk4_text_reads_the_steps_from_the_dataset(report):
    from geardyn.studies.report import Report, rk4_text

    exact = read_netcdf(report / "data" / "bifurcation_dtvms.nc").sel(direction="up")
    rk4 = read_netcdf(report / "data" / "bifurcation_dtvms_rk4.nc")
    rk4.attrs["parameters_json"] = rk4.attrs["parameters_json"].replace(
        f'"steps_per_period": {run_option(rk4, "steps_per_period")}', '"steps_per_period": 77'
    )
    text = rk4_text(Report(report / "scratch"), exact.isel(omega=slice(0, rk4.sizes["omega"])), rk4)
    assert "here 77 steps per mesh period" in text and "RK4, 77 steps/period" in text


def test_contents_links_resolve_and_every_figure_has_a_caption(report):
    text = (report / "index.html").read_text()
    ids = set(re.findall(r' id="([^"]+)"', text))
    links = re.findall(r'<a href="#([^"]+)"', text)
    assert len(links) >= 8 and set(links) <= ids
    figures = re.findall(r"<figure>(.*?)</figure>", text, re.S)
    captions = [
        html.unescape(re.sub("<.*?>", "", c)) for f in figures for c in re.findall(r"<figcaption>(.*?)</", f)
    ]
    assert len(captions) == len(figures) >= 14
    fig6 = [c for c in captions if "Fig. 6" in c]
    assert len(fig6) == 3 and len(set(fig6)) == 3  # the three Fig. 6 panels, each its own caption
    assert "overlaid" in fig6[0] and "DTVMS alone" in fig6[1] and "FTTVMS alone" in fig6[2]


def _paragraphs(md):
    return [b for b in md.split("\n\n") if b.strip() and not b.lstrip().startswith(("|", "#", "-", "!"))]


def test_no_paragraph_is_a_wall_of_text(report, own_report):
    for out in (report, report / "paper-stiffness", own_report):
        longest = max(_paragraphs((out / "README.md").read_text()), key=len)
        assert len(longest) <= MAX_PARAGRAPH, longest[:200]
        for p in re.findall(r"<p>(.*?)</p>", (out / "index.html").read_text(), re.S):
            assert len(html.unescape(re.sub("<.*?>", "", p))) <= MAX_PARAGRAPH


def test_hysteresis_table_is_the_analysis(report):
    """The bands of the report's own data: the wide ones in a table, row for row, the narrow ones
    counted in the text (the quick diagram of chen2026 has only narrow ones)."""
    from geardyn.studies.report.findings import BAND_TABLE_MIN_VALUES

    bands = hysteresis_bands(read_netcdf(report / "data" / "bifurcation_dtvms.nc"))
    assert bands  # the quick diagram has coexisting attractors
    html = (report / "index.html").read_text()
    tables = [t for t in _html_tables(html) if t[0][0] == "hysteresis band Ω"]
    wide = [b for b in bands if b.count >= BAND_TABLE_MIN_VALUES]
    assert [t[1:] for t in tables] == [
        [[f"({b.start:.5f}, {b.end:.5f})", str(b.count), ", ".join(b.up), ", ".join(b.down)] for b in wide]
    ][: len(wide) and 1]
    narrow = [b for b in bands if b.count < BAND_TABLE_MIN_VALUES]
    if narrow:
        assert f"{len(narrow)} narrower band(s) ({sum(b.count for b in narrow)} values)" in html
    with (report / "data" / "hysteresis_dtvms.csv").open() as fh:
        assert len(list(csv.reader(fh))) == 1 + len(bands)


def test_the_route_table_is_the_presets_calibration_record(report):
    """The route section's DTVMS column, recomputed by the report, is the route the chen2026
    preset's [calibration] records (written by the search, re-evaluated by `make validate`): each
    point to 1e-5 in Ω (6 digits recorded, 5 shown); FTTVMS beside it, with the shift."""
    record = tomllib.loads(preset_path("chen2026").read_text())["calibration"]
    (table,) = [t for t in _html_tables((report / "index.html").read_text()) if t[0][0] == "route point"]
    rows = {r[0]: r for r in table[1:]}
    for name, label in REPORT_ROUTE_LABELS.items():
        dtvms, fttvms, shift = (float(v) for v in rows[label][2:5])
        assert dtvms == pytest.approx(record[f"omega_{name}"], abs=1e-5), name
        assert shift == pytest.approx(fttvms - dtvms, abs=1.1e-5), name
    ratio = rows["disengagement, P-1 at Ω = 0.950"][2]
    assert ratio == f"{100 * record['d_p1']:.1f} %"


def test_short_runs_do_not_match_a_paper_interval(tmp_path):
    from geardyn.studies.report import Report, compare_intervals

    def runs(*spec):
        return [Interval(m, a, b, n) for m, a, b, n in spec]

    blip = runs(("P-1", 0.95, 0.9649, 30), ("P-2", 0.965, 0.966, 3), ("P-1", 0.9665, 1.0, 60))
    wide = runs(("P-1", 0.95, 0.9649, 30), ("P-2", 0.965, 0.969, 9), ("P-1", 0.9695, 1.0, 60))
    rows = {}
    for name, model_runs in (("blip", blip), ("wide", wide)):
        rep = Report(tmp_path)
        compare_intervals(rep, {"dtvms": model_runs, "fttvms": model_runs})
        rows[name] = {r["quantity"]: r for r in rep.rows}
    p2 = "DTVMS: period-2 motion"
    assert rows["blip"][p2]["geardyn"] == "isolated only: 3 values at Ω = 0.9650"
    assert rows["blip"][p2]["difference"] == ""
    assert rows["wide"][p2]["geardyn"] == (0.965, 0.969)
    first = "DTVMS: first departure from P-1 (period doubling)"
    assert rows["blip"][first]["geardyn"] is None  # the 3-value P-2 does not count as a departure


# -- in a real browser --------------------------------------------------------------------------
PAGE_CHECKS = """(() => {
  const target = h => document.getElementById(decodeURIComponent(h.slice(1)));
  const toc = document.getElementById('contents');
  const links = toc ? [...toc.nextElementSibling.querySelectorAll('a')] : [];
  const urls = [...document.querySelectorAll('[src],[href]')]
    .map(e => e.getAttribute('src') || e.getAttribute('href')).filter(u => !/^(data:|#)/.test(u));
  const external = urls.filter(u => /^([a-z][a-z0-9+.-]*:|\\/)/i.test(u));
  return {
    images: [...document.images].map(i => ({alt: i.alt, complete: i.complete, width: i.naturalWidth})),
    toc: links.map(a => ({href: a.getAttribute('href'), resolves: !!target(a.getAttribute('href'))})),
    paragraphs: [...document.querySelectorAll('p')].map(p => p.textContent.length),
    tables: [...document.querySelectorAll('table')].map(t => t.rows[0].cells[0].textContent),
    external: external,
    local: urls.filter(u => !external.includes(u)),
    resources: performance.getEntriesByType('resource').map(e => e.name),
  };
})()"""


NO_CHROMIUM = pytest.mark.skipif(
    chromium.BINARY is None, reason="chromium is not installed (apt-get install chromium)"
)


def in_chromium(path: Path, expression: str):
    """(the value of `expression` on the page, a screenshot, the page's errors)."""
    from matplotlib.image import imread

    browser = chromium.Chromium()
    try:
        page = browser.open(path)
        value = page.evaluate(expression)
        shot = imread(io.BytesIO(page.screenshot()), format="png")
        return value, shot, page.errors()
    finally:
        browser.close()


@NO_CHROMIUM
def test_report_in_headless_chromium(report):
    checks, shot, errors = in_chromium(report / "index.html", PAGE_CHECKS)
    assert errors == []  # no console errors, exceptions or failed loads
    assert len(checks["images"]) >= 14
    assert all(i["complete"] and i["width"] > 0 for i in checks["images"]), checks["images"]
    assert len(checks["toc"]) >= 8 and all(t["resolves"] for t in checks["toc"]), checks["toc"]
    assert max(checks["paragraphs"]) <= MAX_PARAGRAPH
    assert "quantity" in checks["tables"]  # the paper-vs-geardyn table rendered
    assert checks["external"] == [] and checks["resources"] == []  # self-contained: the network is closed
    assert checks["local"] == ["paper-stiffness/index.html"]  # the link to the second part, which exists
    assert all((report / u).is_file() for u in checks["local"])
    gray = shot[..., :3].mean(axis=2)
    assert gray.std() > 0.05 and (gray < 0.5).mean() > 0.005  # text and figures, not a blank page


INTERACTIVE_CHECKS = """(() => {
  const fig = document.querySelector('figure.interactive');
  if (!fig) return null;
  const canvas = fig.querySelector('canvas');
  const view = () => JSON.parse(canvas.dataset.view);
  const r = canvas.getBoundingClientRect();
  const at = {clientX: r.left + r.width / 2, clientY: r.top + r.height / 2, bubbles: true, cancelable: true};
  const initial = view();
  canvas.dispatchEvent(new WheelEvent('wheel', {...at, deltaY: -500}));
  const zoomed = view();
  canvas.dispatchEvent(new MouseEvent('mousedown', at));
  window.dispatchEvent(new MouseEvent('mousemove', {...at, clientX: at.clientX + 100}));
  window.dispatchEvent(new MouseEvent('mouseup', at));
  const panned = view();
  canvas.dispatchEvent(new MouseEvent('dblclick', at));
  const reset = view();
  const px = canvas.getContext('2d').getImageData(0, 0, canvas.width, canvas.height).data;
  let ink = 0;
  for (let i = 3; i < px.length; i += 4) if (px[i] > 0) ink++;
  const data = JSON.parse(fig.querySelector('script[type="application/json"]').textContent);
  return {initial, zoomed, panned, reset, ink, pixels: canvas.width * canvas.height,
          points: data.classes.reduce((n, c) => n + c.x.length, 0), caption: fig.textContent};
})()"""


@NO_CHROMIUM
def test_interactive_bifurcation_diagram_zooms_pans_and_resets(report):
    c, _, errors = in_chromium(report / "index.html", INTERACTIVE_CHECKS)
    assert errors == []
    assert c is not None, "no interactive diagram in index.html"
    span = {k: c[k]["x1"] - c[k]["x0"] for k in ("initial", "zoomed", "panned")}
    assert span["zoomed"] == pytest.approx(span["initial"] * 1.0015**-500, rel=1e-9)  # wheel zooms
    assert c["zoomed"]["y1"] - c["zoomed"]["y0"] < c["initial"]["y1"] - c["initial"]["y0"]
    assert span["panned"] == pytest.approx(span["zoomed"]) and c["panned"]["x0"] < c["zoomed"]["x0"]  # drag
    assert c["reset"] == c["initial"]  # double-click restores the whole diagram
    assert c["points"] > 0 and c["ink"] > 0.01 * c["pixels"]  # points and axes drawn
    assert "Interactive diagram" in c["caption"] and "reset view" in c["caption"]


def test_interactive_points_are_the_sweeps(report):
    from geardyn.io.datasets import read_netcdf
    from geardyn.studies.report import interactive_points

    ds = read_netcdf(report / "data" / "bifurcation_dtvms.nc")
    data = json.loads((report / "data" / "bifurcation_dtvms_up.json").read_text())
    assert data == json.loads(json.dumps(interactive_points(ds, "up")))
    up = ds.sel(direction="up")
    for c in data["classes"]:  # a P-n value contributes its n distinct points, not the whole record
        if c["name"].startswith("P-"):
            n = int(c["name"][2:])
            xs, counts = np.unique(c["x"], return_counts=True)
            assert np.all(counts <= n) and set(xs) <= set(up.omega.values[up.motion.values == c["name"]])


def test_the_parameter_table_lists_every_parameter_used():
    """Table 1 as used: every key of the tables the computations read, given or default, with
    its unit — [stiffness] mu among them (it had listed only [pair] and [system] as written)."""
    from geardyn import config
    from geardyn.studies import report

    conf = config.resolve("chen2026", sets=["stiffness.mu=0.07"])
    rows = {r[0]: r[1:] for r in report.parameter_rows(conf, lambda key: "config")}
    assert rows["stiffness.mu"] == [0.07, "", "config"]
    assert rows["pair.module"] == [0.002, "m", "config"]
    assert rows["system.bearing_preload_pinion"] == [0.0, "N", "default"]  # not in the preset
    assert rows["stiffness.variant.shear"][2] == "default"
    for t in report.USED_TABLES:  # every key has its row, unless it holds nothing by default
        for k, key in config.schema()[t].keys.items():
            empty = key.info.is_required() or key.info.get_default(call_default_factory=True) in (None, [])
            assert f"{t}.{k}" in rows or empty or key.target[-1] != k, f"{t}.{k}"
