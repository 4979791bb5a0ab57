"""Gear-train jobs: `modes` (natural frequencies, mode shapes, static loads and the
interference diagram of a train's linear model)."""

from __future__ import annotations

import time
from pathlib import Path

from geardyn.io.datasets import to_json
from geardyn.io.outdir import result_files, write_text
from geardyn.model.train import GearTrain


def modes(config: dict, out: Path, rpm_max: float | None = None, harmonics: int = 3) -> dict:
    """The train's static loads, speeds, modes (linearised at the meshes' mean stiffness, every
    mesh in contact) and its Campbell crossings up to `rpm_max` input rpm (default: where the
    first harmonic of the reference mesh reaches 1.2× the highest natural frequency). Writes
    modes.json and campbell.png."""
    from geardyn.figures import plots
    from geardyn.figures.train import plot_campbell

    t0 = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    train = GearTrain.from_config(config)
    m = train.modes()
    freq = [float(f) for f in m["frequency_Hz"]]
    per_rpm = {mesh.name: train.mesh_frequency_ratio(mesh.name) / 60.0 for mesh in train.mesh}
    if rpm_max is None:
        rpm_max = 1.2 * max(freq) / per_rpm[train.reference_mesh]
    crossings = train.campbell(rpm_max, harmonics)
    name = config.get("meta", {}).get("name") or "gear train"
    summary = {
        "train": name,
        "form": train.form,
        "model": "linearised at each mesh's mean stiffness, every mesh in contact, no friction",
        "coordinates": m["coordinates"],
        "static": {
            "input_torque_N_m": train.static_loads["input_torque"],
            "mesh_load_N": {k: v for k, v in train.static_loads.items() if k != "input_torque"},
        },
        "speed_ratio": {s.name: train.speed_ratio(s.name) for s in train.shaft},
        "mesh": {
            mesh.name: {
                "mean_stiffness_N_per_m": train.mean_stiffness(mesh.name),
                "contact_ratio": train.pair(mesh.name).contact_ratio,
                "mesh_frequency_per_input_rpm_Hz": per_rpm[mesh.name],
            }
            for mesh in train.mesh
        },
        "reference_mesh": train.reference_mesh,
        "natural_frequency_rad_s": train.natural_frequency,
        "modes": [
            {
                "frequency_Hz": f,
                "shape": [float(x) for x in m["shapes"][:, j]],
                "mesh_energy_share": {k: float(v[j]) for k, v in m["mesh_energy"].items()},
            }
            for j, f in enumerate(freq)
        ],
        "campbell": {"input_rpm_max": rpm_max, "harmonics": harmonics, "crossings": crossings},
        "stiffness_notes": sorted({n for k in train.dtvms.values() for n in getattr(k, "notes", [])}),
    }
    write_text(out / "modes.json", to_json(summary) + "\n")
    plots.save(plot_campbell(name, freq, per_rpm, crossings, rpm_max, harmonics), out / "campbell.png")
    summary["files"] = result_files(out)
    summary["wall_time_s"] = time.perf_counter() - t0
    return summary
