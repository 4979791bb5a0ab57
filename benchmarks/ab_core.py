"""A change of the core against the build before it: the same single-trajectory runs timed by two
installations of geardyn, alternating, so that both see the same machine.

    python benchmarks/ab_core.py BEFORE_PYTHON AFTER_PYTHON [ROUNDS]

BEFORE_PYTHON and AFTER_PYTHON are the interpreters of two environments with geardyn installed
(e.g. a worktree of the commit before, built with `make test`). Each round runs every case in
each, best of 3, pinned to one core where `taskset` exists (the other core's load otherwise
enters); the table gives the minima and medians over the rounds and their ratios. Not part of
`make bench`: it needs the second build.
"""

from __future__ import annotations

import json
import shutil
import statistics
import subprocess
import sys

#: (preset, Ω, mesh periods): periodic, impacting and two-sided regimes of the presets.
CASES = [
    ("chen2026", 0.95, 10_000),
    ("chen2026", 0.99, 10_000),
    ("chen2026-paper-stiffness", 0.97, 10_000),
    ("ks1991", 0.94, 15_000),
    ("ks1991", 0.8, 10_000),
]

RUN = """
import json, time, geardyn as gd
try:
    from geardyn.engine.options import Run, solver
except ImportError:  # a build before the layers
    from geardyn.options import Run, solver
out = []
for preset, omega, periods in {cases!r}:
    s = gd.GearBearingSystem.from_preset(preset)
    run = Run(solver=solver("dop853", None, None, None, None), transient=0, periods=periods,
              record_events=False)
    y0 = [float(v) for v in s.static_state()]
    best = float("inf")
    for _ in range(3):
        t = time.perf_counter(); s.core.simulate(omega, y0, run); best = min(best, time.perf_counter() - t)
    out.append(best)
print(json.dumps(out))
"""


def times(python: str) -> list[float]:
    pin = ["taskset", "-c", "1"] if shutil.which("taskset") else []
    code = RUN.format(cases=CASES)
    done = subprocess.run([*pin, python, "-c", code], capture_output=True, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main(before: str, after: str, rounds: int = 8) -> None:
    runs: dict[str, list[list[float]]] = {"before": [], "after": []}
    for _ in range(rounds):
        runs["before"].append(times(before))
        runs["after"].append(times(after))
    print(f"{rounds} rounds, best of 3 each\n")
    print("| case | before [ms] | after [ms] | ratio of the minima | ratio of the medians |")
    print("|---|---|---|---|---|")
    for k, (preset, omega, periods) in enumerate(CASES):
        b = [r[k] for r in runs["before"]]
        a = [r[k] for r in runs["after"]]
        print(
            f"| {preset}, Ω = {omega}, {periods:,} periods | {min(b) * 1e3:.1f} | {min(a) * 1e3:.1f} "
            f"| {min(a) / min(b):.3f} | {statistics.median(a) / statistics.median(b):.3f} |"
        )


if __name__ == "__main__":
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2], int(sys.argv[3]) if len(sys.argv) > 3 else 8)
