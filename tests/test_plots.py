"""Figures show coordinates that vary, with units; legends speak for the panels they sit under."""

import numpy as np
import pytest

import geardyn as gd
from geardyn.analysis.intervals import HysteresisBand
from geardyn.analysis.sweep import bifurcation
from geardyn.engine.simulate import simulate
from geardyn.figures import plots


@pytest.fixture(scope="module")
def system():
    return gd.GearBearingSystem.from_preset("chen2026")


@pytest.fixture(scope="module")
def chaotic(system):
    """Ω = 0.992: chaotic, the teeth separate several times per recorded stretch."""
    return simulate(system, omega=0.992, transient=150, periods=30, samples_per_period=64)


def _points(ax):
    """(x, y) of the marker-only lines of an axes."""
    line = next(ln for ln in ax.lines if ln.get_linestyle() == "None")
    return np.asarray(line.get_xdata()), np.asarray(line.get_ydata())


def test_contact_loss_section_plots_speed_against_phase(chaotic):
    loss = chaotic.event_kind.values == 0
    assert loss.sum() >= 10
    b = chaotic.attrs["half_backlash_m"]
    np.testing.assert_allclose(chaotic.event_delta.values[loss], b, rtol=1e-6)  # δ is b: no coordinate
    fig = plots.plot_phase_portrait(chaotic, section="contact_loss")
    ax = fig.axes[0]
    x, y = _points(ax)
    assert len(x) == loss.sum()
    assert np.ptp(y) > 0.1 * np.abs(y).max()  # δ̇ at loss varies …
    assert np.ptp(x) > 0.05 and np.all((0 <= x) & (x < 1))  # … and so does the phase in the period
    assert ax.get_ylabel() == "δ̇ at contact loss (m/s)"
    assert "mesh phase" in ax.get_xlabel() and "mesh period" in ax.get_xlabel()
    assert ax.get_xlim() == (0.0, 1.0)


def test_contact_loss_bifurcation_diagram_plots_the_loss_speed(system):
    ds = bifurcation(
        system,
        np.linspace(0.98, 1.0, 5),
        transient=100,
        record=32,
        section="contact_loss",
        lyapunov_periods=0,
    )
    fig = plots.plot_bifurcation({"DTVMS": ds})
    ax = fig.axes[0]
    y = np.concatenate([c.get_offsets()[:, 1] for c in ax.collections])
    y = y[np.isfinite(y)]
    assert y.size > 20 and np.ptp(y) > 0.1 * np.abs(y).max()
    speeds = ds.section_delta_dot.sel(direction="up").values
    np.testing.assert_allclose(np.sort(y), np.sort(speeds[np.isfinite(speeds)]))  # δ̇ in m/s as stored
    assert ax.get_ylabel() == "δ̇ at contact loss (m/s)"
    assert "contact-loss section" in ax.get_title()


def test_phase_portraits_share_one_legend(chaotic):
    fig = plots.plot_phase_portraits({"DTVMS, Ω = 0.992": chaotic, "FTTVMS, Ω = 0.992": chaotic})
    assert [ax.get_title() for ax in fig.axes] == ["DTVMS, Ω = 0.992", "FTTVMS, Ω = 0.992"]
    assert all(ax.get_legend() is None for ax in fig.axes)
    (legend,) = fig.legends
    assert [t.get_text() for t in legend.get_texts()] == ["trajectory", "Poincaré (stroboscopic)"]


def test_hysteresis_bands_are_shaded_on_both_panels(system):
    ds = bifurcation(system, np.linspace(0.95, 0.96, 5), transient=50, record=16, lyapunov_periods=0)
    bands = [HysteresisBand(0.9525, 0.955, 2, ("P-1",), ("P-2",)), HysteresisBand(0.96, 0.96, 1, (), ())]
    fig = plots.plot_bifurcation({"DTVMS": ds}, bands=bands)
    ax, ax2 = fig.axes[:2]
    for a in (ax, ax2):
        spans = [p.get_x() for p in a.patches], [p.get_width() for p in a.patches]
        np.testing.assert_allclose(spans[0], [0.95125, 0.95875])  # half a grid step (0.0025) wider
        np.testing.assert_allclose(spans[1], [0.0050, 0.0025])  # a single value is visible
    assert "hysteresis (up ≠ down)" in [t.get_text() for t in ax.get_legend().get_texts()]


# -- titles, empty figures, curve ends ------------------------------------------------------------
@pytest.fixture(scope="module")
def calm_response(tmp_path_factory, monkeypatch_module):
    """`jobs.response` at Ω = 0.1 (no contact loss), its figures kept (file name → Figure)."""
    from geardyn.config import resolve
    from geardyn.jobs import commands as jobs

    kept = {}
    monkeypatch_module.setattr(plots, "save", lambda fig, path: kept.setdefault(path.name, fig))
    config = resolve(preset="chen2026")
    out = tmp_path_factory.mktemp("response")
    summary = jobs.response(
        config, out, 0.1, transient=300, periods=10, samples_per_period=32, csv_stride=None
    )
    return config, summary, kept


@pytest.fixture(scope="module")
def monkeypatch_module():
    with pytest.MonkeyPatch.context() as mp:
        yield mp


def test_response_titles_name_the_config_and_the_stiffness_model(calm_response):
    config, _, figures = calm_response
    name = config["meta"]["name"]
    assert figures
    for file, fig in figures.items():
        made_of = fig.axes[0].get_title().splitlines()[-1]
        assert name in made_of and "DTVMS" in made_of, file


def test_a_response_without_contact_loss_draws_no_empty_section(calm_response):
    _, summary, figures = calm_response
    assert "poincare_contact_loss.png" not in figures
    assert [f["file"] for f in summary["skipped_figures"]] == ["poincare_contact_loss.png"]
    assert "0 events" in summary["skipped_figures"][0]["reason"]


def _jump(line) -> float:
    """The last step of a plotted curve, as a share of its range."""
    y = np.asarray(line.get_ydata(), float)
    return abs(y[-1] - y[-2]) / np.ptp(y)


def test_tvms_curves_end_within_their_periods(system):
    """No sample at the start of the next period, where a pair entering contact jumps k_m."""
    from geardyn.model.stiffness import mesh_stiffness

    k = mesh_stiffness(system.pair, system.mu, system.tvms_variant)
    figures = [
        plots.plot_tvms_mu({0.0: k}),
        plots.plot_dtvms_vs_fttvms(k, {}),
        plots.plot_tvms_datasets({"k_m": k.to_dataset()}),
    ]
    for fig in figures:
        ax = fig.axes[0]
        curve = ax.lines[0]
        assert _jump(curve) < 0.01, ax.get_title()


def test_tvms_titles_name_the_config_and_the_model(tmp_path, monkeypatch):
    from geardyn.config import resolve
    from geardyn.jobs import commands as jobs

    kept = {}
    monkeypatch.setattr(plots, "save", lambda fig, path: kept.setdefault(path.name, fig))
    config = resolve(preset="chen2026")
    jobs.tvms(config, tmp_path)
    assert len(kept) == 3
    for file, fig in kept.items():
        made_of = fig.axes[0].get_title().splitlines()[-1]
        assert config["meta"]["name"] in made_of and "DTVMS" in made_of, file


def test_sweep_titles_name_the_config_and_the_model(system):
    from geardyn.analysis.frequency import curves
    from geardyn.io.datasets import config_attrs

    attrs = config_attrs({"meta": {"name": "my-gearbox"}})
    ds = bifurcation(
        system,
        np.linspace(0.95, 0.96, 3),
        transient=20,
        record=8,
        lyapunov_periods=0,
        signal=True,
        attrs=attrs,
    )
    fr = curves(system, ds).assign_attrs(attrs)
    for fig in (plots.plot_bifurcation({"": ds}), plots.plot_frequency_response({"": fr})):
        made_of = fig.axes[0].get_title().splitlines()[-1]
        assert "my-gearbox" in made_of and "DTVMS" in made_of


def test_branch_lyapunov_panel_shows_unstable_parts_whole():
    from types import SimpleNamespace

    om = np.linspace(0.9, 1.0, 11)
    mu_max = np.where(om > 0.95, 1.0 + 40 * (om - 0.95), 0.5)  # unstable past Ω = 0.95
    branch = SimpleNamespace(
        omega=om,
        section_delta=np.zeros(om.size),
        length_scale=1.0,
        stable=mu_max < 1,
        period=1,
        revolution_period=1,
        multipliers=np.column_stack([mu_max, 0.1 * np.ones(om.size)]),
        points=[],
    )
    ax2 = plots.plot_branches([branch]).axes[1]
    lam = np.log(mu_max)
    drawn = np.concatenate([np.asarray(ln.get_ydata(), float) for ln in ax2.lines])
    assert np.isclose(drawn[np.isfinite(drawn)].max(), lam.max())
    lo, hi = ax2.get_ylim()
    assert lo <= lam.min() and lam.max() <= hi


def _saved_figures(monkeypatch) -> dict:
    """The figures a job saves (file name → Figure), kept instead of written."""
    kept = {}
    monkeypatch.setattr(plots, "save", lambda fig, path: kept.setdefault(path.name, fig))
    return kept


def _made_of(fig) -> str:
    """The line under a figure's title (or suptitle) that names what it was computed from."""
    text = fig._suptitle.get_text() if fig._suptitle else fig.axes[0].get_title()
    return text.splitlines()[-1]


def test_floquet_figures_name_the_config_and_the_model(tmp_path, monkeypatch):
    """`geardyn orbit` and `geardyn continue`: the multipliers' figures as every other."""
    from geardyn.config import resolve
    from geardyn.jobs import commands as jobs

    kept = _saved_figures(monkeypatch)
    config = resolve(preset="chen2026")
    jobs.orbit(config, tmp_path / "o", 0.9)
    jobs.continuation(config, tmp_path / "c", 0.9, 0.905, step=0.005, sweep_points=5)
    assert {"multipliers.png", "branches.png"} <= set(kept)
    for file, fig in kept.items():
        assert config["meta"]["name"] in _made_of(fig) and "DTVMS" in _made_of(fig), file


def test_compare_figures_name_each_config_and_the_model(tmp_path, monkeypatch):
    from geardyn.config import resolve
    from geardyn.jobs import replot

    kept = _saved_figures(monkeypatch)
    configs = {name: resolve(preset=name) for name in ("chen2026", "ks1991")}
    replot.compare(configs, tmp_path, np.array([0.95, 0.96]))
    assert len(kept) == 4  # the TVMS, the frequency response, the bifurcation diagrams up and down
    for file, fig in kept.items():
        made_of = _made_of(fig)
        assert all(name in made_of for name in configs) and "DTVMS" in made_of, (file, made_of)
