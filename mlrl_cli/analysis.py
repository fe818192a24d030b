"""Small functions from result tables to numbers (the analysis layer; reads, never runs)."""
from __future__ import annotations

import numpy as np
import pandas as pd


def window_filter(window: int, n_trials: int):
    """Rows of the first and the last `window` trials, as a read filter (pyarrow DNF)."""
    return [[("trial", "<", window)], [("trial", ">=", n_trials - window)]]


def per_seed_rates(trials: pd.DataFrame, window: int, by: list[str],
                   n_trials: int) -> pd.DataFrame:
    """Capture rate per seed over the first and the last `window` of its `n_trials` trials."""
    first = trials["trial"] < window
    last = trials["trial"] >= n_trials - window
    keys = by + ["seed"]
    early = trials[first].groupby(keys, observed=True)["success"].mean().rename("early")
    late = trials[last].groupby(keys, observed=True)["success"].mean().rename("late")
    return pd.concat([early, late], axis=1).reset_index()


def rate_summary(trials: pd.DataFrame, window: int, by: list[str],
                 n_trials: int) -> pd.DataFrame:
    """Mean and standard deviation (ddof = 1) over seeds of the early and late capture rates."""
    rates = per_seed_rates(trials, window, by, n_trials)
    g = rates.groupby(by, observed=True, sort=False)
    out = pd.DataFrame({
        "seeds": g["seed"].count(),
        "early_mean": g["early"].mean(), "early_std": g["early"].std(ddof=1),
        "late_mean": g["late"].mean(), "late_std": g["late"].std(ddof=1),
    })
    return out.reset_index()


def fmt_mean_std(mean: float, std: float) -> str:
    return f"{mean:.3f} ± {std:.3f}" if np.isfinite(std) else f"{mean:.3f}"
