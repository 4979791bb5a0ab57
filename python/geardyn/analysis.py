"""Reading results: motion intervals over a sweep, printed like the paper's text."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Interval:
    """A run of equal motion class over consecutive sweep values."""

    motion: str
    start: float
    end: float
    count: int

    def __str__(self) -> str:
        return f"{self.motion:<15} ({self.start:.4f}, {self.end:.4f})"


def intervals(ds, direction: str = "up", min_count: int = 1) -> list[Interval]:
    """Runs of equal class along the parameter axis of a bifurcation dataset."""
    pname = ds.attrs["parameter"]
    sub = ds.sel(direction=direction)
    x = sub[pname].values
    motion = sub.motion.values
    runs: list[Interval] = []
    i = 0
    while i < len(x):
        j = i
        while j + 1 < len(x) and motion[j + 1] == motion[i]:
            j += 1
        if j - i + 1 >= min_count:
            runs.append(Interval(str(motion[i]), float(x[i]), float(x[j]), j - i + 1))
        i = j + 1
    return runs


def dominant(runs: list[Interval], min_count: int = 3) -> list[Interval]:
    """The runs of at least `min_count` values, neighbours of equal class merged: isolated
    values next to a bifurcation (where the transient decays too slowly to classify) dropped."""
    out: list[Interval] = []
    for r in runs:
        if r.count < min_count:
            continue
        if out and out[-1].motion == r.motion:
            last = out.pop()
            r = Interval(r.motion, last.start, r.end, last.count + r.count)
        out.append(r)
    return out


def format_intervals(runs: list[Interval]) -> str:
    return "\n".join(str(r) for r in runs)


def parse_range(text: str) -> np.ndarray:
    """'start:stop:count' (inclusive, like numpy.linspace) or a comma-separated list."""
    try:
        if ":" in text:
            a, b, n = text.split(":")
            count = int(n)
            if count < 1:
                raise ValueError
            return np.linspace(float(a), float(b), count)
        return np.array([float(v) for v in text.split(",")])
    except ValueError:
        raise ValueError(f"expected start:stop:count or a comma-separated list, got {text!r}") from None
