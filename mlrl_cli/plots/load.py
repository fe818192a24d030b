"""A results folder, its trials reduced part by part: {learner: Runs} per sweep point.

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
from mlrl_cli.plots.runs import Runs, merge, reduce
from mlrl_cli.results import CONFIG, TRIALS, read_config, read_grid, read_parts, require_columns

PointKey = tuple  # the swept values of one sweep point, in the order of `Results.swept`; () if no sweep


@dataclass
class Results:
    folder: Path
    config: dict[str, Any]
    swept: list[str]                                       # dotted fields of the sweep grid
    runs: dict[PointKey, dict[str, Runs]]                  # point -> learner -> its success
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
        found = {n for runs in self.runs.values() for n in runs}
        return [n for n in order if n in found] + sorted(found - set(order))

    def layers(self, name: str) -> list[dict]:
        layers = self._learner(name).get("layers") or []
        return [layer for layer in layers if isinstance(layer, dict)] if isinstance(layers, list) \
            else []

    def budget(self, point: PointKey) -> tuple[int, int]:
        """(seeds, trials) of the largest learner at a point: what was run there."""
        runs = self.runs[point].values()
        return max(r.n_seeds for r in runs), max(r.n_trials for r in runs)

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


def cells(path: Path, what: str, seeds: np.ndarray, index: np.ndarray, n_index: int
          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows (seed, index) -> (each row's cell in a [seed, index] grid, flat; seed ids; counts
    [seed, index]). No cell may be recorded twice."""
    n_seeds = len(seeds) // n_index
    if n_seeds * n_index == len(seeds) and _in_order(seeds, index, n_seeds, n_index):
        # every seed's every index once, in order, as parts are written: the cells are the rows
        counts = np.ones((n_seeds, n_index), dtype=np.int64)
        return np.arange(len(seeds)), seeds[::n_index].copy(), counts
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
    return flat, uniq, counts.reshape(len(uniq), n_index)


def _in_order(seeds: np.ndarray, index: np.ndarray, n_seeds: int, n_index: int) -> bool:
    """Rows seed by seed in increasing order, each seed's indices 0 ... n_index - 1 in turn."""
    s, i = seeds.reshape(n_seeds, n_index), index.reshape(n_seeds, n_index)
    return bool((s == s[:, :1]).all() and (np.diff(s[:, 0]) > 0).all()
                and (i == np.arange(n_index)).all())


def place(flat: np.ndarray, n_seeds: int, n_index: int, values: np.ndarray, fill) -> np.ndarray:
    """Values of rows at their cells (cells) of a [seed, index] grid; the others hold `fill`."""
    out = np.full(n_seeds * n_index, fill, dtype=np.asarray(fill).dtype)
    out[flat] = values
    return out.reshape(n_seeds, n_index)


def pivot(path: Path, what: str, seeds: np.ndarray, index: np.ndarray, n_index: int,
          values: np.ndarray, fill) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows (seed, index, value) -> (array [seed, index], seed ids, counts [seed, index]).

    No cell may be recorded twice; unrecorded cells hold `fill`.
    """
    flat, uniq, counts = cells(path, what, seeds, index, n_index)
    return place(flat, len(uniq), n_index, values, fill), uniq, counts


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


def open_results(folder: Path) -> Results:
    """A folder's config and sweep grid, its trials not read yet (read_trials)."""
    folder = Path(folder)
    if not folder.is_dir():
        raise ResultsError(f"{folder}: no such results folder")
    config = read_config(folder)
    for key in ("task", "learners"):
        if not isinstance(config.get(key, {}), dict):
            raise ResultsError(f"{folder / CONFIG}: {key}: expected a mapping")
    return Results(folder, config, read_grid(folder), {})


def read_results(folder: Path, curve_windows: tuple[int, ...] = ()) -> Results:
    """A folder's trials as {point: {learner: Runs of success}}; what a task kind reads beyond
    them is its own (TaskKind.results, mlrl_cli.analysis.load). `curve_windows`: the moving
    averages [trials] its figures draw besides the summary window's."""
    return read_trials(open_results(folder), curve_windows)


def read_trials(res: Results, curve_windows: tuple[int, ...] = ()) -> Results:
    """res with its trials read, part by part (read_runs): memory grows with the trials of a
    run, not with its seeds. The summary window is known before reading from config.yaml's
    trials (trials of another number are an error), else only once every run was read."""
    window = _planned_window(res) or _window_of(res)
    for (learner, point), runs in read_runs(res.folder, res.swept, "success", bool, window,
                                            curve_windows,
                                            lambda point: res.value(point, "trials")):
        res.runs.setdefault(point, {})[learner] = runs
        _check_budget(res, point, _what(learner, res.swept, point), runs.n_seeds, runs.n_trials)
    if not res.runs:
        raise ResultsError(f"{res.folder / TRIALS}: no trials in it")
    return res


def summary_window(res: Results) -> int:
    """The config's summary_window [trials], shortened to the shortest run in the results."""
    return _window_of(res)(min(r.n_trials for runs in res.runs.values() for r in runs.values()))


def _window_of(res: Results):
    """summary_window given the shortest run [trials]."""
    return lambda shortest: min(int(res.config.get("summary_window", shortest)), shortest)


def _planned_window(res: Results) -> int | None:
    """summary_window as it will be if the trials are what config.yaml says; None if it does
    not say (trials swept or missing)."""
    trials = res.config.get("trials")
    if "trials" in res.swept or not isinstance(trials, int) or trials < 1:
        return None
    return _window_of(res)(trials)


def trial_runs(res: Results, column: str) -> dict[PointKey, dict[str, Runs]]:
    """Another per-trial column of trials.parquet (e.g. the guiding task's duration [s]) reduced
    as its success was, with the same windows: {point: {learner: Runs}}, whose `on_success`
    sums the column over the successful trials."""
    window = summary_window(res)
    windows = tuple({w for runs in res.runs.values() for r in runs.values() for w in r.curves})
    out: dict[PointKey, dict[str, Runs]] = {}
    for (learner, point), runs in read_runs(
            res.folder, res.swept, column, float, window, windows,
            lambda point: res.budget(point)[1] if point in res.runs else None):
        out.setdefault(point, {})[learner] = runs
    return out


def read_runs(folder: Path, swept: list[str], column: str, dtype, window,
              windows: tuple[int, ...], expected):
    """trials.parquet's `column` per (learner, point), reduced (runs.reduce; `window` the
    summary window, `windows` the figures') part by part: yields ((learner, point), Runs),
    sorted by learner and point. In a part, the seeds with every one of the `expected(point)`
    trials are reduced at once; the others (a seed's trials split over parts) wait for their
    other rows and are merged as grids first. `window` may be a function of the shortest run
    instead: then every seed waits, as the runs' lengths are known only at the end. No cell may
    be recorded twice, and every seed must have every trial."""
    keys = ["learner"] + swept
    extra = [] if column == "success" else [column]
    columns = keys + ["seed", "trial", "success"] + extra
    require_columns(folder, TRIALS, columns)
    path = Path(folder) / TRIALS
    done: dict[tuple, Runs] = {}
    waiting: dict[tuple, list] = {}
    for _, table in read_parts(folder, TRIALS, columns):
        if table.num_rows == 0:
            continue
        seed, trial, success = (column_array(path, table, c, t) for c, t in
                                (("seed", np.int64), ("trial", np.int64), ("success", bool)))
        cols = [success] + [column_array(path, table, c, dtype) for c in extra]
        fills = [False] + [np.asarray(np.nan, dtype)] * len(extra)
        for key, idx in groups(table, keys):
            learner, point = str(key[0]), tuple(plain(v) for v in key[1:])
            group = (learner, point)
            s, t = (seed, trial) if idx is None else (seed[idx], trial[idx])
            n_index = int(t.max()) + 1
            flat, uniq, counts = cells(path, _what(learner, swept, point), s, t, n_index)
            grids = [place(flat, len(uniq), n_index, c if idx is None else c[idx], fill)
                     for c, fill in zip(cols, fills)]
            counts = counts > 0
            whole = counts.all(axis=1) & (isinstance(window, int) and n_index == expected(point))
            if whole.any():   # merged at once: one Runs a group, however many parts
                block = reduce(uniq[whole], grids[-1][whole], grids[0][whole], window, windows)
                done[group] = merge([done[group], block]) if group in done else block
            if not whole.all():
                rest = ~whole
                waiting.setdefault(group, []).append(
                    ([g[rest] for g in grids], uniq[rest], counts[rest]))
    found = sorted(set(done) | set(waiting), key=lambda k: (k[0], *k[1]))
    if not isinstance(window, int) and found:
        window = window(min(max(c[2].shape[1] for c in waiting[g]) for g in found))
    for group in found:
        what = _what(group[0], swept, group[1])
        blocks = [done.pop(group)] if group in done else []
        seen = blocks[0].seeds if blocks else np.array([], np.int64)
        if np.any(seen[1:] == seen[:-1]):     # merge sorts them
            raise ResultsError(f"{path}: {what}: duplicate rows (the same seed and index twice)")
        if group in waiting:
            grids, uniq, counts = _merge(path, what, waiting.pop(group))
            if np.isin(uniq, seen).any():
                raise ResultsError(f"{path}: {what}: duplicate rows (the same seed and index "
                                   "twice)")
            n_trials = max([counts.shape[1]] + [b.n_trials for b in blocks])
            _holes(path, what, uniq, counts.sum(axis=1), n_trials)
            _holes(path, what, seen, np.full(len(seen), blocks[0].n_trials if blocks else 0),
                   n_trials)
            blocks.append(reduce(uniq, grids[-1], grids[0], window, windows))
        yield group, merge(blocks)


def _holes(path: Path, what: str, seeds: np.ndarray, recorded: np.ndarray, n_trials: int):
    """A seed with fewer than n_trials trials recorded (recorded: [seed]) is an error."""
    holes = np.flatnonzero(recorded < n_trials)
    if len(holes):
        raise ResultsError(f"{path}: {what}, seed {int(seeds[holes[0]])}: "
                           f"{int(recorded[holes[0]])} of {n_trials} trials recorded (an "
                           "interrupted run? rerun the same command to finish it)")


def _what(learner: str, swept: list[str], point: PointKey) -> str:
    return f"learner {learner}" + "".join(f", {k} = {v}" for k, v in zip(swept, point))


def groups(table, keys: list[str]):
    """(key values, row indices or None for every row) of each group of `keys` in a part; a
    part that mlrl wrote is one unit's, a single group."""
    if all(len(table.column(k).unique()) == 1 for k in keys):
        yield tuple(table.column(k)[0].as_py() for k in keys), None
        return
    frame = table.select(keys).to_pandas()
    for key, idx in frame.groupby(keys, sort=True, observed=True).indices.items():
        yield (key if isinstance(key, tuple) else (key,)), idx


def _merge(path: Path, what: str, chunks: list):
    """The per-part grids ([columns' grids], seed ids, counts) of one (learner, point) as one
    grid per column over all their seeds."""
    if len(chunks) == 1:
        return chunks[0]
    uniq = np.unique(np.concatenate([u for _, u, _ in chunks]))
    n_index = max(g[0].shape[1] for g, _, _ in chunks)
    out = [np.zeros((len(uniq), n_index), dtype=g.dtype) for g in chunks[0][0]]
    counts = np.zeros((len(uniq), n_index), dtype=bool)
    while chunks:
        grids, seeds, cnt = chunks.pop()
        rows, width = np.searchsorted(uniq, seeds), cnt.shape[1]
        had = counts[rows, :width]
        if (had & cnt).any():
            raise ResultsError(f"{path}: {what}: duplicate rows (the same seed and index twice)")
        for o, g in zip(out, grids):
            o[rows, :width] = np.where(cnt, g, o[rows, :width])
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
