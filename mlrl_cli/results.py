"""The results folder, its one owner: the names of what is in it, the manifest that ties it to
one plan, atomic writes, and the readers (every problem with a folder is one line naming the file):
whole datasets or part by part, and a part's rows as arrays (`column_array`; `pivot` to a
[seed, index] grid; per seed the window rates of the trials, the scores of an evaluation), which
the training run, `mlrl eval` and the figure kit all read through.

    DIR/config.yaml           the resolved config
    DIR/manifest.json         {"kind": train | sweep, "plan", "name", "units"}: the plan it holds
    DIR/sweep.yaml            a sweep's name, grid, learners and seeds
    DIR/trials.parquet/       one part per unit of work, part-<unit>.parquet (written last)
    DIR/<dataset>.parquet/    a task kind's own datasets, one part per unit, named by the kind
                              (the capture task's D_1 snapshots)
    DIR/<file>                a task kind's own files, named by the kind (the guiding
                              predictor's fit)
    DIR/agents/<unit>.npz     each unit's saved agent: what its learner learned and all it
                              needs to go on (SavedAgent; numpy alone reads it); written last,
                              it marks the unit done, to the trials it holds
    DIR/eval.parquet/         `mlrl eval`'s trials of the saved agents, learning off, one part
                              per unit (experiments.evaluate)
    DIR/.lock                 held (an OS lock) by the one run writing the folder; says its process

A part is written to a hidden temporary name and renamed, so a part present is a part complete.
A unit's agent is written after its parts: a unit is done to the trials its agent says, and a
run with more trials continues it from there (its parts rewritten whole, old rows and new).
"""
from __future__ import annotations

import json
import os
import socket
import sys
import zipfile
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from mlrl_cli.errors import ConfigError, ResultsError
from mlrl_cli.plain_parts import Columns, frame_columns, plain_table
from mlrl_cli.schema import load_yaml_file

if TYPE_CHECKING:  # pandas is imported where a DataFrame is made: a run of plain columns skips it
    import pandas as pd

CONFIG = "config.yaml"
MANIFEST = "manifest.json"
SWEEP = "sweep.yaml"
TRIALS = "trials.parquet"
EVAL = "eval.parquet"
EVAL_MEASURES = ("success", "return")   # what `mlrl eval` scores per seed (mean over trials)
AGENTS = "agents"
AGENT = "agent"     # a unit's saved agent beside its tables, as a task kind's runner returns them
LOCK = ".lock"

if sys.platform == "win32":  # pragma: no cover - the same lock through the C runtime
    import msvcrt

    def _try_lock(fd: int) -> bool:
        try:
            msvcrt.locking(fd, msvcrt.LK_NBLCK, 1)
            return True
        except OSError:
            return False
else:
    import fcntl

    def _try_lock(fd: int) -> bool:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return True
        except BlockingIOError:
            return False


# -- holding ---------------------------------------------------------------------------------------

@contextmanager
def hold(out: Path, note=None):
    """Hold the results folder `out` (made if absent) for this process while the block runs.

    The hold is an OS lock on `out/.lock`, so it ends when the process does, however it ends: a
    killed run never blocks the next (its workers die with it: `lifeline`). Forked workers share
    it. A folder already held is refused in one line naming the process that holds it, before
    anything else is written there. The file names its holder while held and is emptied on
    release, so a name found in a free lock is a run that was killed: `note(line)` is told that
    its hold is taken over.
    """
    out = Path(out)
    path = out / LOCK
    if out.is_dir() and not path.exists() and not (out / MANIFEST).exists() \
            and any(out.iterdir()):
        raise ConfigError(f"{out}: exists and is not an mlrl results folder; use another --out")
    made = not path.exists()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as e:
        raise ConfigError(f"{out}: cannot write there ({e.strerror or e})") from None
    held = False
    try:
        if not _try_lock(fd):
            raise ConfigError(f"{out}: in use by another mlrl run ({_holder(fd)}); wait for it "
                              "to end or use another --out")
        held = True
        previous = os.pread(fd, 200, 0)
        try:
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{os.getpid()} {socket.gethostname()}\n".encode(), 0)
        except OSError as e:
            if made:
                path.unlink(missing_ok=True)   # ours, just made: leave no empty lock behind
            raise ConfigError(f"{out}: cannot write there ({e.strerror or e})") from None
        if previous.strip() and note is not None:
            note(f"{out}: the run that held it ({_holder_of(previous)}) ended without "
                 "releasing it (killed?); taken over")
        yield
    finally:
        if held:
            try:
                os.ftruncate(fd, 0)    # released in order: nobody to name
            except OSError:
                pass
        os.close(fd)  # releases the lock; the file stays (removing it would race a newcomer)


def _holder_of(text: bytes) -> str:
    holder = text.decode(errors="replace").split()
    return f"process {holder[0]} on {holder[1]}" if len(holder) >= 2 else "another process"


def _holder(fd: int) -> str:
    return _holder_of(os.pread(fd, 200, 0))


# -- writing ---------------------------------------------------------------------------------------

@contextmanager
def atomic_path(path: Path):
    """Yield a hidden temporary path beside `path`; rename it onto `path` when the block ends
    without error, so `path` is either absent or complete."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.parent / f".{path.name}.{os.getpid()}.tmp"
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def write_atomic(table: pa.Table, path: Path) -> None:
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp, compression="zstd")


def write_text_atomic(path: Path, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def part_path(out: Path, dataset: str, unit: str) -> Path:
    """Where the unit named `unit` writes its part of `dataset`."""
    return out / dataset / f"part-{unit}.parquet"


def is_complete(out: Path, unit: str, trials: int) -> bool:
    """Whether the unit is on disk to `trials` trials (its agent, written last, says so)."""
    return unit_trials(out, unit) == trials


# -- saved agents ----------------------------------------------------------------------------------

@dataclass
class SavedAgent:
    """A unit's learner at the end of its trials, one row per seed, and all it needs to go on
    exactly: its tables, how often each value was updated, each seed's random streams (the
    states of their bit generators, by stream name) and the trials done.

    `q` and `updates` are [seed, cell, action] (float64, int64), all layers in one table as
    the learner lays them out (`meta["layers"]`: each layer's inputs, weight, step size, first
    cell and number of cells); a reference policy has neither. `meta` holds what the task kind
    needs besides (the number of actions; the guiding task: which predictor)."""

    learner: str
    seeds: list[int]
    trials: int
    streams: list[dict]
    q: np.ndarray | None = None
    updates: np.ndarray | None = None
    meta: dict = field(default_factory=dict)

    def tables_only(self) -> "SavedAgent":
        """Its tables without its streams: a runner given it starts them at trial 0 on fresh
        streams of the seeds it is given (an evaluation)."""
        return SavedAgent(self.learner, self.seeds, 0, [], self.q, self.updates, self.meta)

    def seed_row(self, seed: int) -> int:
        if seed not in self.seeds:
            raise ResultsError(f"learner {self.learner}: no saved agent of seed {seed} "
                               f"(seeds {', '.join(map(str, self.seeds))})")
        return self.seeds.index(seed)


def agent_path(out: Path, unit: str) -> Path:
    return Path(out) / AGENTS / f"{unit}.npz"


def agent_paths(out: Path) -> list[Path]:
    return sorted((Path(out) / AGENTS).glob("*.npz"))


def write_agent(path: Path, agent: SavedAgent) -> None:
    """The agent as an .npz (numpy alone reads it: np.load), written atomically. Its entries
    carry a fixed date, so that the same agent is the same bytes (np.savez stamps the time)."""
    arrays = {"learner": np.array(agent.learner), "seeds": np.asarray(agent.seeds, np.int64),
              "trials": np.array(agent.trials, np.int64),
              "streams": np.array(json.dumps(agent.streams)),
              # in its order: a layer's inputs are ordered (the last component varies fastest)
              "meta": np.array(json.dumps(agent.meta))}
    if agent.q is not None:
        arrays["q"], arrays["updates"] = agent.q, agent.updates
    with atomic_path(Path(path)) as tmp:
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
            for name, array in arrays.items():
                entry = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
                entry.compress_type = zipfile.ZIP_DEFLATED
                with z.open(entry, "w", force_zip64=True) as f:
                    np.lib.format.write_array(f, np.asanyarray(array), allow_pickle=False)


def read_agent(path: Path) -> SavedAgent:
    """A saved agent, or a ResultsError naming the file."""
    try:
        with np.load(path, allow_pickle=False) as z:
            q = z["q"] if "q" in z.files else None
            return SavedAgent(str(z["learner"]), z["seeds"].tolist(), int(z["trials"]),
                              json.loads(str(z["streams"])), q,
                              z["updates"] if q is not None else None, json.loads(str(z["meta"])))
    except FileNotFoundError:
        raise ResultsError(f"{path}: missing") from None
    except (OSError, KeyError, ValueError, zipfile.BadZipFile) as e:
        raise ResultsError(f"{path}: corrupt saved agent ({str(e).splitlines()[0]})") from None


def unit_trials(out: Path, unit: str) -> int:
    """The trials a unit has on disk (0: none), as its agent says; a unit whose trials part
    is gone has none (it runs again from its first trial)."""
    path = agent_path(out, unit)
    if not path.is_file() or not part_path(out, TRIALS, unit).is_file():
        return 0
    try:
        with np.load(path, allow_pickle=False) as z:
            return int(z["trials"])
    except (OSError, KeyError, ValueError, zipfile.BadZipFile) as e:
        raise ResultsError(f"{path}: corrupt saved agent ({str(e).splitlines()[0]})") from None


class ForeignAgent(ResultsError):
    """A saved agent that is not its unit's (another learner's or other seeds'): never
    continued from."""


def check_unit_files(out: Path, unit: str, learner: str, seeds: list[int], trials: int) -> None:
    """A unit's files on disk hold what its agent says, `trials` trials of each of its `seeds`:
    the agent is this unit's (its learner and seeds; else ForeignAgent) and reads whole, and the
    trials part has a row per seed and trial (else a ResultsError naming the file: truncated or
    corrupt, so the unit is run again)."""
    path = agent_path(out, unit)
    agent = read_agent(path)
    if agent.learner != learner or list(agent.seeds) != list(seeds):
        raise ForeignAgent(
            f"{path}: the saved agent of learner {agent.learner}, seeds "
            f"{', '.join(map(str, agent.seeds))}, not of this unit (learner {learner}, seeds "
            f"{', '.join(map(str, seeds))}): copied from another unit? Remove it (the unit then "
            "runs again from its first trial)")
    part = part_path(out, TRIALS, unit)
    try:
        rows = pq.ParquetFile(part).metadata.num_rows
    except (pa.ArrowException, OSError) as e:
        raise ResultsError(f"{part}: corrupt or unreadable parquet ({str(e).splitlines()[0]})") \
            from None
    if rows != trials * len(seeds):
        raise ResultsError(f"{part}: {rows:,} rows where its agent's {trials:,} trials of "
                           f"{len(seeds)} seeds make {trials * len(seeds):,}")


def arrow_table(table: pd.DataFrame | Columns) -> pa.Table:
    """A part's table in Arrow, from a pandas DataFrame or from plain columns: the same columns
    give the same table either way (plain_parts: numpy's buffers, a schema of its own)."""
    if isinstance(table, pa.Table):
        return table
    return plain_table(table if isinstance(table, dict) else frame_columns(table))


def with_columns(table: pd.DataFrame | Columns, values: dict) -> pd.DataFrame | Columns:
    """`table` with a column per item of `values` holding that value in every row."""
    if not isinstance(table, dict):
        for key, value in values.items():
            table[key] = value
        return table
    return {**table, **values}


def continued_part(out: Path, dataset: str, unit: str, new, start: int, seeds) -> pa.Table:
    """A continued unit's part of `dataset`: its rows on disk from before trial `start` (the
    trials before it; the snapshots taken at or before it), then `new`'s, in the order an
    uninterrupted run writes them: by seed as listed, then trial, for the trials; snapshot
    after snapshot for the others. Rows a killed continuation left past `start` are dropped."""
    path = part_path(out, dataset, unit)
    if new is None:
        new_table = None
    else:
        new_table = arrow_table(new)
    if not path.is_file():
        return new_table
    try:
        old = pq.read_table(path)
    except (pa.ArrowException, OSError) as e:
        raise ResultsError(f"{path}: corrupt or unreadable parquet ({str(e).splitlines()[0]})") from None
    trial = old["trial"].to_numpy()
    old = old.filter(pa.array(trial < start if dataset == TRIALS else trial <= start))
    table = old if new_table is None else pa.concat_tables([old, new_table.cast(old.schema)])
    if dataset == TRIALS:
        position = {s: i for i, s in enumerate(seeds)}
        order = np.lexsort((table["trial"].to_numpy(),
                            np.array([position[s] for s in table["seed"].to_numpy()])))
        table = table.take(pa.array(order))
    return table.combine_chunks()


def unit_datasets(out: Path, unit: str) -> list[str]:
    """The datasets that hold a part of this unit."""
    return sorted(p.parent.name for p in Path(out).glob(f"*.parquet/part-{unit}.parquet"))


def write_parts(out: Path, unit: str, tables: dict[str, pd.DataFrame | Columns]) -> None:
    """A unit's parts, {dataset: table}; the trials part last, so that it marks the unit done."""
    for dataset in sorted(tables, key=lambda name: name == TRIALS):
        write_atomic(arrow_table(tables[dataset]), part_path(out, dataset, unit))


def remove_stale_temporaries(out: Path) -> None:
    """Temporaries left by a run that was killed (their parts were never renamed)."""
    if not out.is_dir():
        return
    for sub in (out, out / AGENTS, *sorted(p for p in out.glob("*.parquet") if p.is_dir())):
        for tmp in sub.glob(".*.tmp"):
            tmp.unlink(missing_ok=True)


def claim(out: Path, plan: str, run: str, name: str, units: int, resolved_yaml: str,
          extra_files: dict[str, str] | None = None,
          lengths: dict[str, int] | None = None, replaces: str | None = None) -> None:
    """Claim `out` for the plan whose hash is `plan` (`run`: train or sweep, `name`: the
    experiment's): write config.yaml, the extra files and the manifest, with `lengths`, the
    trials each learner is run to (a train whose learners have different lengths: config.yaml
    holds the last command's trials, the manifest every learner's). A folder holding another
    plan's results, or anything that is not a results folder, is refused; but for the plan
    `replaces`, one whose units are all this plan's (learners added to its run), this plan
    takes the folder over."""
    manifest = out / MANIFEST
    old = read_manifest(out) if manifest.is_file() else None
    failed = old is not None and old.get("plan") != plan and not _holds_results(out)
    if failed:
        old = None    # a claim whose run computed nothing (it failed): the new one replaces it
    if old is not None and old.get("plan") not in (plan, replaces):
        raise ConfigError(
            f"{out}: holds results of a different {old.get('kind', 'run')} "
            f"({old.get('name', '?')}, plan {old.get('plan')}); this one is plan {plan}. "
            "Use another --out or remove the folder (a folder takes a config that adds "
            "learners to its run, not one that changes its task, seeds, grid or learners)")
    if old is None and not failed and out.exists() and any(p.name != LOCK
                                                           for p in out.iterdir()):
        raise ConfigError(f"{out}: exists and is not an mlrl results folder; use another --out")
    new = {"kind": run, "plan": plan, "name": name, "units": units,
           **({"lengths": lengths} if lengths else {})}
    try:
        write_text_atomic(out / CONFIG, resolved_yaml)
        for file, text in (extra_files or {}).items():
            write_text_atomic(out / file, text)
        if old is None or old.get("plan") != plan or (lengths and old.get("lengths") != lengths):
            write_text_atomic(manifest, json.dumps({**(old or {}), **new}, indent=1))
    except OSError as e:     # a full disk: the atomic writes left nothing half-written
        raise ConfigError(f"{out}: cannot write there ({e.strerror or e})") from None


def _holds_results(out: Path) -> bool:
    """Whether a claimed folder holds anything a run computed: a file in one of its datasets
    (trials.parquet/, agents/, a kind's own) rather than only the claim's top-level files."""
    return any(p.is_dir() and any(q.is_file() and not q.name.startswith(".")
                                  for q in p.rglob("*"))
               for p in out.iterdir())


def read_manifest(folder: Path) -> dict:
    """manifest.json as a mapping, or a one-line error naming what is wrong with it."""
    path = Path(folder) / MANIFEST
    try:
        manifest = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError, OSError):
        raise ConfigError(f"{path}: corrupt manifest (not JSON)") from None
    if not isinstance(manifest, dict):
        raise ConfigError(f"{path}: corrupt manifest (not a mapping)")
    lengths = manifest.get("lengths", {})
    if not isinstance(lengths, dict) or not all(
            isinstance(k, str) and type(v) is int and v >= 0 for k, v in lengths.items()):
        raise ConfigError(f"{path}: corrupt manifest (lengths: expected learner: trials)")
    return manifest


def learner_lengths(folder: Path) -> dict[str, int]:
    """The trials each learner of a train was run to, as its manifest records them ({} if it
    records none: a sweep, or a folder of an older mlrl, whose learners all have config.yaml's
    trials)."""
    if not (Path(folder) / MANIFEST).is_file():
        return {}
    return dict(read_manifest(folder).get("lengths", {}))


def trial_columns(learner: str, seeds, success, steps, returns, first: int = 0) -> Columns:
    """The per-trial table as plain columns: one row per (seed, trial), the columns every task
    writes, from outcomes [run, trial] of trials first, first + 1, ..."""
    n_runs, n_trials = success.shape
    return {
        "learner": learner,
        "seed": np.repeat(np.asarray(seeds, dtype=np.int64), n_trials),
        "trial": np.tile(np.arange(first, first + n_trials, dtype=np.int64), n_runs),
        "success": success.reshape(-1),
        "steps": steps.reshape(-1).astype(np.int64),
        "return": returns.reshape(-1).astype(np.float64),
    }


def trials_table(learner: str, seeds, success, steps, returns, first: int = 0) -> pd.DataFrame:
    """The per-trial table (trial_columns) as a DataFrame, for a task that adds its own columns."""
    import pandas as pd

    columns = trial_columns(learner, seeds, success, steps, returns, first)
    n_rows = len(columns["seed"])
    columns["learner"] = np.repeat(np.array([learner], dtype=object), n_rows)
    return pd.DataFrame(columns)


# -- reading ---------------------------------------------------------------------------------------

def read_parts(folder: Path, name: str, columns: list[str]):
    """A results dataset one part at a time: yields (part path, pyarrow Table of `columns`), so
    that a reader holds one part's rows, never the whole dataset's."""
    for part in part_paths(folder, name):
        yield part, read_part(part, columns)


def part_paths(folder: Path, name: str) -> list[Path]:
    """The parts of a results dataset, in the order readers take them."""
    path = Path(folder) / name
    if not path.exists():
        raise ResultsError(f"{path}: missing (is {folder} an mlrl results folder?)")
    parts = sorted(path.glob("part-*.parquet")) if path.is_dir() else [path]
    if not parts:
        raise ResultsError(f"{path}: no result parts in it")
    return parts


def read_part(part: Path, columns: list[str]):
    """One part of a results dataset as a pyarrow Table of `columns` (memory-mapped and read
    as one file: a quarter faster than pq.read_table's dataset, in one chunk a column; in the
    calling thread, as readers read parts side by side: pyarrow's threads for a part's few
    columns only cost)."""
    try:
        with pq.ParquetFile(part, memory_map=True,
                            read_dictionary=[c for c in ("learner",) if c in columns]) as f:
            return f.read(columns=columns, use_threads=False)
    except (pa.ArrowException, OSError, KeyError) as e:
        raise ResultsError(f"{part}: corrupt or unreadable parquet ({str(e).splitlines()[0]})") from None


def dataset_columns(folder: Path, name: str) -> list[str]:
    """The columns of a dataset's first part ([] if it has none, or it cannot be read: the
    readers report that in one line)."""
    parts = sorted((Path(folder) / name).glob("part-*.parquet"))
    try:
        return list(pq.read_schema(parts[0]).names) if parts else []
    except Exception:  # noqa: BLE001 - read_parts reports unreadable parts in one line
        return []


def require_columns(folder: Path, name: str, columns: list[str]) -> None:
    """Name the missing column instead of letting the reader call the file corrupt."""
    parts = sorted((Path(folder) / name).glob("part-*.parquet"))
    for part in parts:
        try:
            have = set(pq.read_schema(part).names)
        except Exception:  # noqa: BLE001 - read_part reports unreadable parts in one line
            return
        missing = [c for c in columns if c not in have]
        if missing:
            raise ResultsError(f"{part}: missing column{'s' if len(missing) > 1 else ''} "
                               f"{', '.join(missing)}")


def read_config(folder: Path) -> dict:
    path = Path(folder) / CONFIG
    if not path.is_file():
        raise ResultsError(f"{path}: missing (is {folder} an mlrl results folder?)")
    data = load_yaml_file(path, ResultsError)
    if not isinstance(data, dict):
        raise ResultsError(f"{path}: expected a mapping")
    return data


def read_grid(folder: Path) -> list[str]:
    """The swept fields of a sweep folder (the keys of sweep.yaml's `grid`), [] for a train folder."""
    path = Path(folder) / SWEEP
    if not path.exists():
        return []
    data = load_yaml_file(path, ResultsError)
    grid = data.get("grid") if isinstance(data, dict) else None
    if not isinstance(grid, dict) or not grid:
        raise ResultsError(f"{path}: expected a mapping `grid: {{dotted.field: [values...]}}`")
    return [str(k) for k in grid]


def has_results(folder: Path) -> bool:
    """A folder with a config and trials in it (however complete)."""
    folder = Path(folder)
    return (folder / CONFIG).is_file() and (folder / TRIALS).exists()


# -- a dataset's rows as arrays: per seed, per (seed, index) cell ---------------------------------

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


def duplicate(path: Path, what: str) -> ResultsError:
    """The error of a (learner, point) group with a cell recorded twice."""
    return ResultsError(f"{path}: {what}: duplicate rows (the same seed and index twice)")


def cells(path: Path, what: str, seeds: np.ndarray, index: np.ndarray, n_index: int
          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows (seed, index) -> (each row's cell in a [seed, index] grid, flat, or None when the
    rows are the cells in order; seed ids; counts [seed, index]). No cell may be recorded
    twice."""
    n_seeds = len(seeds) // n_index
    if n_seeds * n_index == len(seeds) and _in_order(seeds, index, n_seeds, n_index):
        # every seed's every index once, in order, as parts are written: the cells are the rows
        return None, seeds[::n_index].copy(), np.ones((n_seeds, n_index), dtype=np.int64)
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
        raise duplicate(path, what)
    return flat, uniq, counts.reshape(len(uniq), n_index)


def _in_order(seeds: np.ndarray, index: np.ndarray, n_seeds: int, n_index: int) -> bool:
    """Rows seed by seed in increasing order, each seed's indices 0 ... n_index - 1 in turn."""
    s, i = seeds.reshape(n_seeds, n_index), index.reshape(n_seeds, n_index)
    return bool((s == s[:, :1]).all() and (np.diff(s[:, 0]) > 0).all()
                and (i == np.arange(n_index)).all())


def place(flat: np.ndarray, n_seeds: int, n_index: int, values: np.ndarray, fill) -> np.ndarray:
    """Values of rows at their cells (cells) of a [seed, index] grid; the others hold `fill`."""
    if flat is None:
        return np.asarray(values, dtype=np.asarray(fill).dtype).reshape(n_seeds, n_index)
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


def window_rate(scores: np.ndarray, window: int, where: str) -> np.ndarray:
    """Per seed: the mean success over the first or the last `window` trials -> [seed]."""
    window = min(window, scores.shape[-1])
    part = scores[..., :window] if where == "first" else scores[..., -window:]
    return part.mean(axis=-1)


def seed_scores(head: dict, rows, measures: tuple[str, ...]) -> dict:
    """A unit's per-trial rows (columns `seed`, `trained` and each of `measures`) as per-seed
    scores: `head` (what was run: learner, swept values), the seeds in the order they first
    appear, the trials the agent had trained, the fewest trials a seed was scored on, and each
    measure's mean over the seed's trials."""
    seed = np.asarray(rows["seed"])
    seeds = list(dict.fromkeys(seed.tolist()))
    return {**head, "seed": np.asarray(seeds, dtype=np.int64),
            "trained": int(np.asarray(rows["trained"])[0]),
            "evaluated": int(min(np.count_nonzero(seed == s) for s in seeds)),
            **{m: np.array([np.asarray(rows[m], dtype=float)[seed == s].mean() for s in seeds])
               for m in measures}}


def seed_window_rates(path: Path, what: str, seeds: np.ndarray, trials: np.ndarray,
                      success: np.ndarray, window: int,
                      n_trials: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per seed: the rate over its first and its last `window` of `n_trials` trials
    (window_rate), from rows (seed, trial, success) holding at least those trials.
    Returns (seed ids, first rates, last rates)."""
    first, last = trials < window, trials >= n_trials - window
    early, uniq, _ = pivot(path, f"{what}, first trials", seeds[first], trials[first], window,
                           success[first], False)
    late, _, _ = pivot(path, f"{what}, last trials", seeds[last],
                       trials[last] - (n_trials - window), window, success[last], False)
    return uniq, window_rate(early, window, "first"), window_rate(late, window, "last")
