"""The summary `mlrl train` and `mlrl sweep` print: per learner (and sweep point), the rate over
the first and the last `summary_window` trials, mean and std over seeds, from the per-seed
rates of every unit (experiments.runner.window_rates: returned by the units run, read back for
those skipped as complete); and, for a kind whose learners a column measures too (the
return: TaskKind.measures), the same of that column, read from the finished results folder.
In numpy: a run never imports pandas for it (plain_parts)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from mlrl_cli.plots.load import read_results, trial_runs
from mlrl_cli.results import Columns


def measure_rates(folder: Path, column: str) -> list[Columns]:
    """Per unit-like group (learner and sweep point) of a finished results folder: each seed's
    mean of the per-trial `column` over its first and last summary window, as window_rates
    gives the rates (the columns summarize_rates takes)."""
    res = read_results(folder)
    return [{"learner": learner, **dict(zip(res.swept, point)), "seed": runs.seeds,
             "early": runs.first, "late": runs.last}
            for point, by_learner in trial_runs(res, column).items()
            for learner, runs in by_learner.items()]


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


def fmt_mean_std(mean: float, std: float, digits: int = 3) -> str:
    return f"{mean:.{digits}f} ± {std:.{digits}f}" if np.isfinite(std) else f"{mean:.{digits}f}"
