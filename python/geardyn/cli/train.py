"""The gear-train subcommands: `geardyn modes` (the linear model of a train: static loads,
natural frequencies, mode shapes and the interference diagram)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from geardyn.cli.app import _report, _resolve, _run, command
from geardyn.cli.options import Config, Json, Out, Sets
from geardyn.cli.running import _locked, _status

#: The preset `geardyn modes` reads when given neither --preset nor --config.
DEFAULT_TRAIN = "two-stage"


@command()
def modes(
    preset: Annotated[
        str | None, typer.Option("--preset", help=f"built-in preset name (default {DEFAULT_TRAIN})")
    ] = None,
    config: Config = None,
    sets: Sets = None,
    rpm_max: Annotated[
        float | None,
        typer.Option(
            "--rpm-max",
            min=1.0,
            help="top of the interference diagram's input speed in rpm (default: "
            "1.2× the highest natural frequency on the reference mesh's first harmonic)",
        ),
    ] = None,
    harmonics: Annotated[
        int, typer.Option("--harmonics", min=1, max=20, help="mesh harmonics drawn and crossed")
    ] = 3,
    out: Out = Path("out/modes"),
    as_json: Json = False,
):
    """A gear train's linear model: static mesh loads, natural frequencies, mode shapes, Campbell diagram."""
    from geardyn.jobs import train as jobs

    conf = _resolve(preset or (None if config else DEFAULT_TRAIN), config, sets)
    with _locked(out), _status(as_json, "computing the train's statics, modes and interference diagram"):
        s = _run(jobs.modes, conf, out, rpm_max=rpm_max, harmonics=harmonics)
    lines = [f"{s['train']}: {s['form']} form, {len(s['coordinates'])} coordinates ({s['model']})"]
    lines.append(f"  input torque {s['static']['input_torque_N_m']:.5g} N m")
    for name, w in s["static"]["mesh_load_N"].items():
        k = s["mesh"][name]["mean_stiffness_N_per_m"]
        lines.append(f"  mesh {name}: static load {w:.5g} N, mean stiffness {k:.5e} N/m")
    freqs = ", ".join(f"{m['frequency_Hz']:.1f}" for m in s["modes"])
    lines.append(f"  natural frequencies [Hz]: {freqs}")
    c = s["campbell"]
    lines.append(
        f"  {len(c['crossings'])} crossing(s) of the mesh harmonics 1–{c['harmonics']} "
        f"up to {c['input_rpm_max']:.0f} rpm"
    )
    for x in c["crossings"][:6]:
        lines.append(
            f"    {x['input_rpm']:8.0f} rpm: {x['harmonic']}× {x['mesh']} meets {x['frequency_Hz']:.1f} Hz "
            f"(mode {x['mode']}, {100 * x['mesh_energy_share']:.0f} % of its strain energy in {x['mesh']})"
        )
    lines.append(f"wrote {len(s['files'])} files to {out}  ({s['wall_time_s']:.2f} s)")
    _report(s, as_json, lines)
