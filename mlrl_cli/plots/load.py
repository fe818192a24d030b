"""A results folder as arrays: {learner: success[seed, trial]} per sweep point.

Reads only the trials, config.yaml and (for a sweep) sweep.yaml through mlrl_cli.results, the
folder's owner; every problem is a one-line ResultsError naming the file. Knows no task kind.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mlrl_cli.errors import ResultsError
from mlrl_cli.plots import stats as st
from mlrl_cli.results import CONFIG, TRIALS, read_config, read_dataset, read_grid, require_columns

PointKey = tuple  # the swept values of one sweep point, in the order of `Results.swept`; () if no sweep


@dataclass
class Results:
    folder: Path
    config: dict[str, Any]
    swept: list[str]                                       # dotted fields of the sweep grid
    success: dict[PointKey, dict[str, np.ndarray]]         # point -> learner -> bool [seed, trial]
    seeds: dict[PointKey, dict[str, np.ndarray]]           # point -> learner -> seed ids
    notes: list[str] = field(default_factory=list)         # e.g. fewer seeds than configured

    @property
    def task(self) -> dict[str, Any]:
        return self.config.get("task", {})

    @property
    def kind(self) -> str:
        """The task kind (config.yaml's task.kind), '' if it names none."""
        return str(self.task.get("kind", ""))

    def _learner(self, name: str) -> dict:
        spec = self.config.get("learners", {}).get(name, {})
        return spec if isinstance(spec, dict) else {}

    def learner_kind(self, name: str) -> str:
        return str(self._learner(name).get("kind", "td"))

    def references(self) -> list[str]:
        return [n for n in self.learner_names() if self.learner_kind(n) == "reference"]

    def learner_names(self) -> list[str]:
        """Learners in config order, then any others found in the data."""
        order = list(self.config.get("learners", {}))
        found = {n for runs in self.success.values() for n in runs}
        return [n for n in order if n in found] + sorted(found - set(order))

    def layers(self, name: str) -> list[dict]:
        layers = self._learner(name).get("layers") or []
        return [layer for layer in layers if isinstance(layer, dict)] if isinstance(layers, list) \
            else []

    def budget(self, point: PointKey) -> tuple[int, int]:
        """(seeds, trials) of the largest learner at a point: what was run there."""
        runs = self.success[point].values()
        return max(a.shape[0] for a in runs), max(a.shape[1] for a in runs)

    def value(self, point: PointKey, dotted: str, default: Any = None) -> Any:
        """A task/config value at a sweep point: the swept value if swept, else the config's."""
        if dotted in self.swept:
            return point[self.swept.index(dotted)]
        node: Any = self.config
        for part in dotted.split("."):
            if not isinstance(node, dict) or part not in node:
                return default
            node = node[part]
        return node


def mlrl_learner(results: Results) -> str | None:
    """The learner the comparisons are about: `mlrl` if present, else the first with >= 2 layers."""
    names = results.learner_names()
    if "mlrl" in names:
        return "mlrl"
    multi = [n for n in names if len(results.layers(n)) >= 2]
    return multi[0] if multi else None


def pivot(path: Path, what: str, seeds: np.ndarray, index: np.ndarray, n_index: int,
           values: np.ndarray, fill) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows (seed, index, value) -> (array [seed, index], seed ids, counts [seed, index]).

    No cell may be recorded twice; unrecorded cells hold `fill`.
    """
    uniq, inv = np.unique(seeds, return_inverse=True)
    if index.min() < 0 or index.max() >= n_index:
        raise ResultsError(f"{path}: {what}: index {int(index.min())} ... {int(index.max())} "
                           f"outside 0 ... {n_index - 1}")
    flat = inv * n_index + index
    counts = np.bincount(flat, minlength=len(uniq) * n_index)
    if counts.max() > 1:
        raise ResultsError(f"{path}: {what}: duplicate rows (the same seed and index twice)")
    out = np.full(len(uniq) * n_index, fill, dtype=np.asarray(fill).dtype)
    out[flat] = values
    return out.reshape(len(uniq), n_index), uniq, counts.reshape(len(uniq), n_index)


def seed_window_rates(path: Path, what: str, seeds: np.ndarray, trials: np.ndarray,
                      success: np.ndarray, window: int,
                      n_trials: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per seed: the rate over its first and its last `window` of `n_trials` trials
    (stats.window_rate), from rows (seed, trial, success) holding at least those trials.
    Returns (seed ids, first rates, last rates)."""
    first, last = trials < window, trials >= n_trials - window
    early, uniq, _ = pivot(path, f"{what}, first trials", seeds[first], trials[first], window,
                           success[first], False)
    late, _, _ = pivot(path, f"{what}, last trials", seeds[last],
                       trials[last] - (n_trials - window), window, success[last], False)
    return uniq, st.window_rate(early, window, "first"), st.window_rate(late, window, "last")


def read_results(folder: Path) -> Results:
    """A folder's trials as {point: {learner: success [seed, trial]}}; what a task kind reads
    beyond them is its own (TaskKind.results, mlrl_cli.analysis.load)."""
    folder = Path(folder)
    if not folder.is_dir():
        raise ResultsError(f"{folder}: no such results folder")
    config = read_config(folder)
    for key in ("task", "learners"):
        if not isinstance(config.get(key, {}), dict):
            raise ResultsError(f"{folder / CONFIG}: {key}: expected a mapping")
    swept = read_grid(folder)
    keys = ["learner"] + swept
    columns = keys + ["seed", "trial", "success"]
    require_columns(folder, TRIALS, columns)
    trials = read_dataset(folder, TRIALS, columns=columns)
    if trials.empty:
        raise ResultsError(f"{folder / 'trials.parquet'}: no trials in it")
    path = folder / TRIALS
    seed, trial, success = (column_array(path, trials, c, t) for c, t in
                            (("seed", np.int64), ("trial", np.int64), ("success", bool)))
    groups = trials.groupby(keys, sort=True, observed=True).indices
    del trials          # the arrays above are all that is needed from here: halve the memory
    res = Results(folder, config, swept, {}, {})
    for key, idx in groups.items():
        key = key if isinstance(key, tuple) else (key,)
        learner, point = str(key[0]), tuple(plain(v) for v in key[1:])
        n_trials = int(trial[idx].max()) + 1
        what = f"learner {learner}" + "".join(f", {k} = {v}" for k, v in zip(swept, point))
        arr, uniq, counts = pivot(path, what, seed[idx], trial[idx], n_trials, success[idx], False)
        holes = np.flatnonzero(counts.sum(axis=1) < n_trials)
        if len(holes):
            s = int(uniq[holes[0]])
            raise ResultsError(f"{path}: {what}, seed {s}: {int(counts[holes[0]].sum())} of "
                               f"{n_trials} trials recorded (an interrupted run? rerun the same "
                               "command to finish it)")
        res.success.setdefault(point, {})[learner] = arr
        res.seeds.setdefault(point, {})[learner] = uniq
        _check_budget(res, point, what, len(uniq), n_trials)
    return res


def trial_values(res: Results, column: str) -> dict[PointKey, dict[str, np.ndarray]]:
    """Another per-trial column of trials.parquet (e.g. the guiding task's duration [s]) as
    {point: {learner: float [seed, trial]}}, seeds in the order of `res.seeds`."""
    folder = res.folder
    keys = ["learner"] + res.swept
    columns = keys + ["seed", "trial", column]
    require_columns(folder, TRIALS, columns)
    df = read_dataset(folder, TRIALS, columns=columns)
    path = folder / TRIALS
    seed, trial, values = (column_array(path, df, c, t) for c, t in
                           (("seed", np.int64), ("trial", np.int64), (column, float)))
    out: dict[PointKey, dict[str, np.ndarray]] = {}
    for key, idx in df.groupby(keys, sort=True, observed=True).indices.items():
        key = key if isinstance(key, tuple) else (key,)
        learner, point = str(key[0]), tuple(plain(v) for v in key[1:])
        n_trials = res.success[point][learner].shape[1]
        arr, _, _ = pivot(path, f"learner {learner}, {column}", seed[idx], trial[idx], n_trials,
                           values[idx], np.nan)
        out.setdefault(point, {})[learner] = arr
    return out


def column_array(path: Path, df, name: str, dtype) -> np.ndarray:
    """A column as a numpy array of `dtype`; nulls would silently become False or 0."""
    try:
        if df[name].isna().any():
            raise ValueError
        return df[name].to_numpy(dtype)
    except (TypeError, ValueError):
        raise ResultsError(f"{path}: column {name}: missing or non-{np.dtype(dtype).name} "
                           "values") from None


def _check_budget(res: Results, point: PointKey, what: str, n_seeds: int, n_trials: int) -> None:
    """Fewer seeds than configured: an unfinished run, worth a note (its figures still draw);
    a different number of trials than configured: results that do not belong to config.yaml."""
    seeds = res.value(point, "seeds")
    want = seeds if isinstance(seeds, int) else len(seeds) if isinstance(seeds, list) else None
    if want is not None and n_seeds < want:
        res.notes.append(f"{what}: {n_seeds} of {want} seeds recorded (an unfinished run?); "
                         "the figures and statistics use those")
    trials = res.value(point, "trials")
    if isinstance(trials, int) and n_trials != trials:
        raise ResultsError(f"{res.folder / 'trials.parquet'}: {what}: {n_trials:,} trials per "
                           f"seed, but {res.folder / CONFIG} says trials: {trials:,}")


def fmt_value(v) -> str:
    """A swept value as text: 0.0225, not 0.022500000000000003."""
    return f"{v:g}" if isinstance(v, float) else str(v)


def plain(v):
    """numpy scalars to Python ones, so points print and compare plainly."""
    return v.item() if hasattr(v, "item") else v
