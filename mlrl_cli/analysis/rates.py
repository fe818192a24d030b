"""The summary `mlrl train` and `mlrl sweep` print: per learner (and sweep point), the rate over
the first and the last `window` trials, mean and std over seeds. From the per-seed rates the
units of the run returned; units skipped as already complete are read back, only those trials."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from mlrl_cli.plots.load import seed_window_rates
from mlrl_cli.results import TRIALS, read_dataset


def window_filter(window: int, n_trials: int):
    """Rows of the first and the last `window` trials, as a read filter (pyarrow DNF)."""
    return [[("trial", "<", window)], [("trial", ">=", n_trials - window)]]


def per_seed_rates(trials: pd.DataFrame, window: int, by: list[str],
                   n_trials: int) -> pd.DataFrame:
    """Per group of `by` and seed: the rate over its first and its last `window` trials of
    `n_trials` (plots.load.seed_window_rates), from the rows of those trials."""
    frames = []
    for key, part in trials.groupby(by, observed=True, sort=True):
        key = key if isinstance(key, tuple) else (key,)
        seeds, early, late = seed_window_rates(
            TRIALS, ", ".join(f"{k} {v}" for k, v in zip(by, key)),
            part["seed"].to_numpy(np.int64), part["trial"].to_numpy(np.int64),
            part["success"].to_numpy(bool), window, n_trials)
        frames.append(pd.DataFrame({**dict(zip(by, key)), "seed": seeds, "early": early,
                                    "late": late}))
    return pd.concat(frames, ignore_index=True)


def summarize_rates(rates: pd.DataFrame, by: list[str]) -> pd.DataFrame:
    """Mean and standard deviation (ddof = 1) over seeds of the early and late rates."""
    g = rates.groupby(by, observed=True, sort=False)
    out = pd.DataFrame({
        "seeds": g["seed"].count(),
        "early_mean": g["early"].mean(), "early_std": g["early"].std(ddof=1),
        "late_mean": g["late"].mean(), "late_std": g["late"].std(ddof=1),
    })
    return out.reset_index()


def rate_summary(trials: pd.DataFrame, window: int, by: list[str],
                 n_trials: int) -> pd.DataFrame:
    """summarize_rates of the per-seed rates of a trials table."""
    return summarize_rates(per_seed_rates(trials, window, by, n_trials), by)


def train_summary(out: Path, window: int, n_trials: int, by: list[str],
                  rates: list[pd.DataFrame] = (), read_units: list[str] | None = None
                  ) -> pd.DataFrame:
    """The summary of a run: the per-seed `rates` its units returned, with those of the units
    named `read_units` (skipped, already complete; None: every unit) read from the folder,
    only their first and last `window` trials."""
    frames = list(rates)
    if read_units is None or read_units:
        trials = read_dataset(out, TRIALS, columns=by + ["seed", "trial", "success"],
                              filters=window_filter(window, n_trials), units=read_units)
        frames.append(per_seed_rates(trials, window, by, n_trials))
    # in seed order whatever order the units finished in: the same sums, the same last digit
    rates = pd.concat(frames, ignore_index=True).sort_values(by + ["seed"], kind="stable")
    return summarize_rates(rates, by)


def fmt_mean_std(mean: float, std: float) -> str:
    return f"{mean:.3f} ± {std:.3f}" if np.isfinite(std) else f"{mean:.3f}"
