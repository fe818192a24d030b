"""The summary `mlrl train` and `mlrl sweep` print: per learner (and sweep point), the rate over
the first and the last `window` trials, mean and std over seeds. Reads only those trials."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from mlrl_cli.plots import stats as st
from mlrl_cli.plots.load import pivot
from mlrl_cli.results import TRIALS, read_dataset


def window_filter(window: int, n_trials: int):
    """Rows of the first and the last `window` trials, as a read filter (pyarrow DNF)."""
    return [[("trial", "<", window)], [("trial", ">=", n_trials - window)]]


def per_seed_rates(trials: pd.DataFrame, window: int, by: list[str],
                   n_trials: int) -> pd.DataFrame:
    """Per group of `by` and seed: the rate over its first and its last `window` trials of
    `n_trials` (stats.window_rate), from the rows of those trials."""
    frames = []
    for key, part in trials.groupby(by, observed=True, sort=True):
        key = key if isinstance(key, tuple) else (key,)
        seed, trial = part["seed"].to_numpy(np.int64), part["trial"].to_numpy(np.int64)
        success = part["success"].to_numpy(bool)
        first, last = trial < window, trial >= n_trials - window
        early, seeds, _ = pivot(TRIALS, "first trials", seed[first], trial[first], window,
                                success[first], False)
        late, _, _ = pivot(TRIALS, "last trials", seed[last], trial[last] - (n_trials - window),
                           window, success[last], False)
        frames.append(pd.DataFrame({**dict(zip(by, key)), "seed": seeds,
                                    "early": st.window_rate(early, window, "first"),
                                    "late": st.window_rate(late, window, "last")}))
    return pd.concat(frames, ignore_index=True)


def rate_summary(trials: pd.DataFrame, window: int, by: list[str],
                 n_trials: int) -> pd.DataFrame:
    """Mean and standard deviation (ddof = 1) over seeds of the early and late rates."""
    rates = per_seed_rates(trials, window, by, n_trials)
    g = rates.groupby(by, observed=True, sort=False)
    out = pd.DataFrame({
        "seeds": g["seed"].count(),
        "early_mean": g["early"].mean(), "early_std": g["early"].std(ddof=1),
        "late_mean": g["late"].mean(), "late_std": g["late"].std(ddof=1),
    })
    return out.reset_index()


def train_summary(out: Path, window: int, n_trials: int, by: list[str]) -> pd.DataFrame:
    """rate_summary of a results folder, reading only the first and the last `window` trials."""
    trials = read_dataset(out, TRIALS, columns=by + ["seed", "trial", "success"],
                          filters=window_filter(window, n_trials))
    return rate_summary(trials, window, by, n_trials)


def fmt_mean_std(mean: float, std: float) -> str:
    return f"{mean:.3f} ± {std:.3f}" if np.isfinite(std) else f"{mean:.3f}"
