"""`mlrl eval`'s numbers: per learner (and swept values), each measure's mean over seeds with
its 95% bootstrap interval over seeds (plots.stats, as every interval of the project)."""
from __future__ import annotations

import numpy as np

from mlrl_cli.analysis.rates import sort_key
from mlrl_cli.plots.stats import estimate, mean
from mlrl_cli.results import Columns

MEASURES = ("success", "return")


def summarize_eval(scores: list[Columns], by: list[str]) -> list[dict]:
    """Per value of `by`: seeds, the trials trained (lowest and highest) and, for each of
    MEASURES, (mean, low, high) over the seeds' scores, the seeds in their order."""
    groups: dict[str, list[Columns]] = {}
    for s in scores:
        groups.setdefault(repr([s[c] for c in by]), []).append(s)
    rows = []
    for group in sorted(groups.values(), key=lambda g: sort_key(tuple(g[0][c] for c in by))):
        seeds = np.concatenate([g["seed"] for g in group])
        order = np.argsort(seeds, kind="stable")
        trained = [g["trained"] for g in group]
        row = {**{c: group[0][c] for c in by}, "seeds": len(seeds),
               "trained": (min(trained), max(trained))}
        for measure in MEASURES:
            values = np.concatenate([g[measure] for g in group])[order]
            row[measure] = estimate((values,), mean)
        rows.append(row)
    return rows


def fmt_interval(point: float, low: float, high: float, spec: str = ".3f") -> str:
    """`mean [low, high]`, each as `spec` formats it (the mean alone without an interval)."""
    if not np.isfinite(low):
        return f"{point:{spec}}"
    return f"{point:{spec}} [{low:{spec}}, {high:{spec}}]"
