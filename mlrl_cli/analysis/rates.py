"""The summary `mlrl train` and `mlrl sweep` print: per learner (and sweep point), the rate over
the first and the last `window` trials, mean and std over seeds. From the per-seed rates the
units of the run returned; units skipped as already complete are read back, only those trials.
In numpy: a run's start-up never imports pandas (plain_parts)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from mlrl_cli.plots.load import seed_window_rates
from mlrl_cli.results import TRIALS, Columns, part_path, read_part


def part_rates(part: Path, window: int, by: list[str], n_trials: int) -> Columns:
    """A unit's per-seed rates over its first and its last `window` of `n_trials` trials
    (plots.load.seed_window_rates), read back from its trials part, with its values of `by`
    (one of each in a part: a unit is one learner at one point)."""
    table = read_part(part, by + ["seed", "trial", "success"])
    key = {c: table.column(c)[0].as_py() for c in by}
    seeds, early, late = seed_window_rates(
        part, ", ".join(f"{k} {v}" for k, v in key.items()),
        table.column("seed").to_numpy(), table.column("trial").to_numpy(),
        table.column("success").to_numpy(zero_copy_only=False), window, n_trials)
    return {**key, "seed": seeds, "early": early, "late": late}


def sort_key(values: tuple) -> tuple:
    """Numbers in their order, then strings in theirs, then any other value a grid sweeps (a
    dict, None) by its text."""
    return tuple((0, v, "") if isinstance(v, (int, float)) else
                 (1, 0, v) if isinstance(v, str) else (2, 0, repr(v)) for v in values)


def summarize_rates(rates: list[Columns], by: list[str]) -> list[dict]:
    """Per value of `by` (sort_key's order): the number of seeds and the mean and standard
    deviation (ddof = 1; NaN for one seed) over seeds of the early and late rates.

    Sums are exact (math.fsum, then one rounding): the rates are fractions of a window, so
    their means often fall on a printed digit's halfway point, and a sum rounded at each step
    would print either neighbour depending on the order of the seeds (and its library)."""
    groups: dict[str, list[Columns]] = {}
    for r in rates:
        groups.setdefault(repr([r[c] for c in by]), []).append(r)
    rows = []
    for group in sorted(groups.values(), key=lambda g: sort_key(tuple(g[0][c] for c in by))):
        row = {**{c: group[0][c] for c in by}, "seeds": sum(len(r["seed"]) for r in group)}
        for what in ("early", "late"):
            values = np.concatenate([r[what] for r in group]).tolist()
            mean = math.fsum(values) / len(values)
            row[f"{what}_mean"] = mean
            row[f"{what}_std"] = (math.sqrt(math.fsum((v - mean) ** 2 for v in values)
                                            / (len(values) - 1))
                                  if len(values) > 1 else float("nan"))
        rows.append(row)
    return rows


def train_summary(out: Path, window: int, n_trials: int, by: list[str],
                  rates: list[Columns] = (), read_units: list[str] = ()) -> list[dict]:
    """The summary of a run (summarize_rates): from the per-seed `rates` its units returned,
    with those of the units named `read_units` (skipped, already complete) read back from the
    folder."""
    read = [part_rates(part_path(out, TRIALS, unit), window, by, n_trials) for unit in read_units]
    return summarize_rates([*rates, *read], by)


def fmt_mean_std(mean: float, std: float) -> str:
    return f"{mean:.3f} ± {std:.3f}" if np.isfinite(std) else f"{mean:.3f}"
