"""The report's interactive bifurcation diagram: its points (data/NAME.json), its HTML figure
and the pan-and-zoom script report_viewer.js shipped beside this module."""

from __future__ import annotations

import html
import json
import re
from pathlib import Path

import numpy as np

from geardyn.figures import plots
from geardyn.io import outdir


def interactive_points(ds, direction: str, digits: int = 5) -> dict:
    """The stroboscopic points of one sweep direction for the interactive diagram: per motion
    class (colours as in the static figures) the (Ω, δ [µm]) pairs, repeated points of a value
    kept once at `digits` significant digits; a P-n value gives its last n points (one period of
    the orbit: rounding alone can split one point that straddles a digit)."""
    sub = ds.sel(direction=direction)
    x, y = sub.omega.values, sub.section_delta.values * plots.MICRO
    motion = sub.motion.values
    colors = plots._class_colors(list(dict.fromkeys(motion)))
    classes = []
    for name, color in colors.items():
        xs, ys = [], []
        period = re.match(r"P-(\d+)", str(name))
        for i in np.flatnonzero(motion == name):
            points = y[i][np.isfinite(y[i])]
            if period:
                points = points[-int(period.group(1)) :]
            values = np.unique(np.array([float(f"{v:.{digits}g}") for v in points]))
            xs += [float(x[i])] * len(values)
            ys += values.tolist()
        classes.append({"name": str(name), "color": color, "x": xs, "y": ys})
    finite = y[np.isfinite(y)]
    pad = 0.05 * (np.ptp(finite) or 1.0) if finite.size else 1.0
    return {
        "x_label": "Ω",
        "y_label": "stroboscopic δ (µm)",
        "x_range": [float(x.min()), float(x.max())],
        "y_range": [float(finite.min() - pad), float(finite.max() + pad)] if finite.size else [0.0, 1.0],
        "classes": classes,
    }


def interactive_html(name: str, caption: str, out: Path) -> str:
    """The figure of an interactive diagram: a canvas, its data as JSON (with "</" escaped, so
    that no string in it can close the script element) and a legend with a reset button (the
    viewer script, report_viewer.js, is added once at the end of the page)."""
    text = outdir.current(out / "data" / f"{name}.json").read_text()
    embedded = text.replace("</", "<\\/")
    legend = "".join(
        f'<span style="color:{c["color"]}">■</span> {html.escape(c["name"])} '
        for c in json.loads(text)["classes"]
    )
    return (
        f'<figure class="interactive" id="{name}"><canvas style="width:100%;height:460px;'
        f'cursor:grab;border:1px solid #ddd"></canvas><div>{legend}<button type="button">reset view'
        f'</button></div><script type="application/json">{embedded}</script>'
        f"{caption}</figure>"
    )


def viewer_script() -> str:
    """The pan-and-zoom script of the interactive diagrams (shipped with the package)."""
    from importlib.resources import files

    return files("geardyn.studies.report").joinpath("report_viewer.js").read_text()
