"""A results folder as arrays: {learner: success[seed, trial]} per sweep point.

Reads only the trials, config.yaml and (for a sweep) sweep.yaml through mlrl_cli.results, the
folder's owner; every problem is a one-line ResultsError naming the file. Knows no task kind.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from mlrl_cli.errors import ResultsError
from mlrl_cli.plots import stats as st
from mlrl_cli.results import CONFIG, TRIALS, read_config, read_grid, read_parts, require_columns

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
    change = np.flatnonzero(seeds[1:] != seeds[:-1]) + 1
    if len(seeds) and (seeds[change] > seeds[change - 1]).all():
        # rows grouped by seed in increasing order, as parts are written: no sort needed
        uniq = seeds[np.concatenate([[0], change])]
        inv = np.zeros(len(seeds), dtype=np.int64)
        inv[change] = 1
        inv = np.cumsum(inv)
    else:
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
    beyond them is its own (TaskKind.results, mlrl_cli.analysis.load). Read part by part: the
    memory is a byte per trial, not a table of rows."""
    folder = Path(folder)
    if not folder.is_dir():
        raise ResultsError(f"{folder}: no such results folder")
    config = read_config(folder)
    for key in ("task", "learners"):
        if not isinstance(config.get(key, {}), dict):
            raise ResultsError(f"{folder / CONFIG}: {key}: expected a mapping")
    swept = read_grid(folder)
    path = folder / TRIALS
    res = Results(folder, config, swept, {}, {})
    for (learner, point), (arr, uniq, counts) in _read_grids(folder, swept, "success", bool,
                                                             False):
        n_trials = arr.shape[1]
        what = _what(learner, swept, point)
        holes = np.flatnonzero(counts.sum(axis=1) < n_trials)
        if len(holes):
            s = int(uniq[holes[0]])
            raise ResultsError(f"{path}: {what}, seed {s}: {int(counts[holes[0]].sum())} of "
                               f"{n_trials} trials recorded (an interrupted run? rerun the same "
                               "command to finish it)")
        res.success.setdefault(point, {})[learner] = arr
        res.seeds.setdefault(point, {})[learner] = uniq
        _check_budget(res, point, what, len(uniq), n_trials)
    if not res.success:
        raise ResultsError(f"{path}: no trials in it")
    return res


def trial_values(res: Results, column: str) -> dict[PointKey, dict[str, np.ndarray]]:
    """Another per-trial column of trials.parquet (e.g. the guiding task's duration [s]) as
    {point: {learner: float [seed, trial]}}, seeds in the order of `res.seeds`."""
    out: dict[PointKey, dict[str, np.ndarray]] = {}
    for (learner, point), (arr, _, _) in _read_grids(res.folder, res.swept, column, float,
                                                     np.nan):
        n_trials = res.success[point][learner].shape[1]
        out.setdefault(point, {})[learner] = arr[:, :n_trials]
    return out


def _read_grids(folder: Path, swept: list[str], column: str, dtype, fill):
    """trials.parquet's `column` per (learner, point): yields ((learner, point), (values
    [seed, trial], seed ids, counts [seed, trial] as bool)), sorted by learner and point.
    Built part by part: each part's rows are pivoted at once and merged into its group's grid,
    so no table of all the rows is ever held. No cell may be recorded twice; unrecorded cells
    hold `fill`."""
    keys = ["learner"] + swept
    columns = keys + ["seed", "trial", column]
    require_columns(folder, TRIALS, columns)
    path = Path(folder) / TRIALS
    chunks: dict[tuple, list] = {}
    for _, table in read_parts(folder, TRIALS, columns):
        if table.num_rows == 0:
            continue
        seed, trial, values = (column_array(path, table, c, t) for c, t in
                               (("seed", np.int64), ("trial", np.int64), (column, dtype)))
        for key, idx in _groups(table, keys):
            learner, point = str(key[0]), tuple(plain(v) for v in key[1:])
            s, t, v = (seed, trial, values) if idx is None else (seed[idx], trial[idx], values[idx])
            arr, uniq, counts = pivot(path, _what(learner, swept, point), s, t,
                                      int(t.max()) + 1, v, fill)
            chunks.setdefault((learner, point), []).append((arr, uniq, counts > 0))
    for key in sorted(chunks, key=lambda k: (k[0], *k[1])):
        learner, point = key
        yield key, _merge(path, _what(learner, swept, point), chunks.pop(key), fill)


def _what(learner: str, swept: list[str], point: PointKey) -> str:
    return f"learner {learner}" + "".join(f", {k} = {v}" for k, v in zip(swept, point))


def _groups(table, keys: list[str]):
    """(key values, row indices or None for every row) of each group of `keys` in a part; a
    part that mlrl wrote is one unit's, a single group."""
    if all(len(table.column(k).unique()) == 1 for k in keys):
        yield tuple(table.column(k)[0].as_py() for k in keys), None
        return
    frame = table.select(keys).to_pandas()
    for key, idx in frame.groupby(keys, sort=True, observed=True).indices.items():
        yield (key if isinstance(key, tuple) else (key,)), idx


def _merge(path: Path, what: str, chunks: list, fill):
    """The per-part grids of one (learner, point) as one grid over all their seeds."""
    if len(chunks) == 1:
        return chunks[0]
    uniq = np.unique(np.concatenate([u for _, u, _ in chunks]))
    n_index = max(a.shape[1] for a, _, _ in chunks)
    out = np.full((len(uniq), n_index), fill, dtype=chunks[0][0].dtype)
    counts = np.zeros((len(uniq), n_index), dtype=bool)
    while chunks:
        arr, seeds, cnt = chunks.pop()
        rows, width = np.searchsorted(uniq, seeds), arr.shape[1]
        had = counts[rows, :width]
        if (had & cnt).any():
            raise ResultsError(f"{path}: {what}: duplicate rows (the same seed and index twice)")
        out[rows, :width] = np.where(cnt, arr, out[rows, :width])
        counts[rows, :width] = had | cnt
    return out, uniq, counts


def column_array(path: Path, table, name: str, dtype) -> np.ndarray:
    """A column of a pandas or pyarrow table as a numpy array of `dtype`; nulls would silently
    become False or 0."""
    try:
        col = table[name]
        nulls = col.null_count if isinstance(col, pa.ChunkedArray) else int(col.isna().sum())
        if nulls:
            raise ValueError
        return np.asarray(col.to_numpy()).astype(dtype, copy=False)
    except (TypeError, ValueError, pa.ArrowException):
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
