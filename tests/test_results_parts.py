"""A part built from plain columns is the part pandas would have written, byte for byte."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from mlrl_cli import plain_parts
from mlrl_cli.plain_parts import array_of, plain_table
from mlrl_cli.results import TRIALS, part_path, trial_columns, trials_table, with_columns, \
    write_parts


def test_plain_columns_and_a_dataframe_write_the_same_bytes(tmp_path):
    rng = np.random.default_rng(0)
    success = rng.random((3, 50)) < 0.3
    steps = rng.integers(1, 11, (3, 50))
    returns = np.where(success, 1.0, -1.0)
    swept = {"task.agent_var": 0.15, "task.steps_per_trial": 10, "note": "x"}
    frame = with_columns(trials_table("mlrl", [2, 5, 9], success, steps, returns), swept)
    columns = with_columns(trial_columns("mlrl", [2, 5, 9], success, steps, returns), swept)
    write_parts(tmp_path / "a", "u", {TRIALS: frame})
    write_parts(tmp_path / "b", "u", {TRIALS: columns})
    a, b = (part_path(tmp_path / d, TRIALS, "u").read_bytes() for d in "ab")
    assert a == b
    back = pd.read_parquet(part_path(tmp_path / "b", TRIALS, "u"))
    assert back["seed"].tolist() == [2] * 50 + [5] * 50 + [9] * 50
    assert back["task.steps_per_trial"].eq(10).all() and back["learner"].eq("mlrl").all()


# -- without pandas: arrays from numpy's buffers, the schema from a cache ------------------------

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("values, type", [
    (np.arange(13, dtype=np.int64) * 7 - 40, pa.int64()),
    (np.array([0.5, -np.inf, 1e-300, 2.0]), pa.float64()),
    (np.arange(5, dtype=np.int32), pa.int32()),
    (np.random.default_rng(1).random(21) < 0.5, pa.bool_()),   # not a multiple of 8 bits
    (np.array(["mlrl", "", "sarsa1", "é"], dtype=object), pa.large_string()),
    (np.array(["a", "bc"], dtype=object), pa.string()),
    ("reference2", pa.large_string()),
    ("", pa.large_string()),
    (0.15, pa.float64()),
    (np.float32(0.5), pa.float32()),
    (10, pa.int64()),
    (True, pa.bool_()),
    (np.arange(12, dtype=np.int64)[::3], pa.int64()),   # a strided view
    (np.arange(12, dtype=np.uint8), pa.uint8()),
])
def test_an_array_from_buffers_holds_what_pyarrow_would_make(values, type):
    n = len(values) if np.ndim(values) == 1 else 11
    assert plain_parts.is_plain(values)
    made = array_of(values, type, n)
    expected = (pa.array(values, type=type) if np.ndim(values) == 1
                else pa.repeat(pa.scalar(values, type=type), n))
    made.validate(full=True)
    assert made.type == type and made.null_count == expected.null_count == 0
    assert made.equals(expected)


def test_a_plain_table_is_the_table_pandas_would_give(tmp_path):
    rng = np.random.default_rng(2)
    columns = {"learner": "mlrl", "seed": np.repeat(np.arange(3), 4),
               "trial": np.tile(np.arange(4), 3), "updated": rng.random(12) < 0.5,
               "d1": rng.random(12), "task.agent_var": 0.15, "note": "x"}
    frame = pd.DataFrame({k: v if np.ndim(v) else [v] * 12 for k, v in columns.items()})
    assert plain_table(columns).equals(pa.Table.from_pandas(frame, preserve_index=False),
                                       check_metadata=True)


def _bytes(table: pa.Table) -> bytes:
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink, compression="zstd")
    return sink.getvalue().to_pybytes()


@pytest.mark.parametrize("column", [
    {"a": 1, "b": [2, 3]},                          # a dict a grid sweeps: a struct in Arrow
    None,
    2**63,                                          # beyond int64: pandas makes it uint64
    np.array([0.5, np.nan, 0.25, 1.0]),             # pandas writes NaN as a null
    float("nan"),
    np.array([1, 2.5, 3.5, 4], dtype=object),       # not all strings: pandas decides
    np.array([True, None, False, True], dtype=object),
    np.array(["2026-12-13"] * 4, dtype="datetime64[s]"),
])
def test_a_table_with_any_other_column_is_the_one_pandas_writes(column, monkeypatch, tmp_path):
    monkeypatch.setenv("MLRL_CACHE_DIR", str(tmp_path))
    table = {"learner": "mlrl", "seed": np.arange(4), "x": column}
    assert not plain_parts.is_plain(column)
    frame = pd.DataFrame({k: v if np.ndim(v) == 1 else [v] * 4 for k, v in table.items()})
    assert _bytes(plain_table(table)) == _bytes(pa.Table.from_pandas(frame, preserve_index=False))
    assert not list(tmp_path.iterdir())  # nothing cached: its type depends on its values


def test_columns_of_different_lengths_are_refused():
    with pytest.raises(ValueError, match=r"one number of rows, not \[3, 10\]"):
        plain_table({"a": np.arange(3), "b": np.arange(10), "learner": "x"})


def test_without_a_home_the_parts_are_written_and_nothing_is_cached(monkeypatch):
    monkeypatch.delenv("MLRL_CACHE_DIR", raising=False)
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)

    def no_home():
        raise RuntimeError("Could not determine home directory.")

    monkeypatch.setattr(Path, "home", staticmethod(no_home))
    monkeypatch.setattr(plain_parts, "_SCHEMAS", {})
    assert plain_parts.cache_dir() is None
    table = plain_table({"learner": "mlrl", "seed": np.arange(3), "hit": np.ones(3, bool)})
    assert table.column("seed").to_pylist() == [0, 1, 2]


WRITE_A_PART = f"""
import sys
import numpy as np
sys.path.insert(0, {str(ROOT)!r})
from mlrl_cli.results import TRIALS, trial_columns, with_columns, write_parts
rng = np.random.default_rng(0)
success = rng.random((2, 30)) < 0.3
columns = trial_columns("mlrl", [4, 7], success, rng.integers(1, 11, (2, 30)),
                        np.where(success, 1.0, -1.0))
write_parts(__import__("pathlib").Path(sys.argv[1]), "u",
            {{TRIALS: with_columns(columns, {{"task.agent_var": 0.15}})}})
print("pandas" in sys.modules)
"""


def _write_a_part(out: Path, cache: Path) -> tuple[bool, bytes]:
    """In a fresh process (its own module cache): (imported pandas, the part's bytes)."""
    env = {**os.environ, "MLRL_CACHE_DIR": str(cache)}
    res = subprocess.run([sys.executable, "-c", WRITE_A_PART, str(out)], env=env,
                         capture_output=True, text=True, check=True)
    return res.stdout.split() == ["True"], part_path(out, TRIALS, "u").read_bytes()


def test_a_cached_schema_writes_the_same_bytes_without_importing_pandas(tmp_path):
    cache = tmp_path / "cache"
    cold_pandas, cold = _write_a_part(tmp_path / "cold", cache)
    assert cold_pandas and len(list(cache.glob("part-schema-*.arrow"))) == 1
    warm_pandas, warm = _write_a_part(tmp_path / "warm", cache)
    assert not warm_pandas and warm == cold


def test_a_corrupt_or_unwritable_cache_costs_pandas_not_the_bytes(tmp_path):
    cache = tmp_path / "cache"
    _, expected = _write_a_part(tmp_path / "first", cache)
    (entry,) = cache.glob("part-schema-*.arrow")
    entry.write_bytes(b"not arrow")
    used_pandas, again = _write_a_part(tmp_path / "corrupt", cache)
    assert used_pandas and again == expected
    assert pa.ipc.read_schema(pa.py_buffer(entry.read_bytes())).names[0] == "learner"  # rewritten
    blocked = tmp_path / "a-file"
    blocked.write_text("")  # the cache dir cannot be made under a file
    used_pandas, unwritable = _write_a_part(tmp_path / "unwritable", blocked / "cache")
    assert used_pandas and unwritable == expected


def test_the_cache_key_holds_the_columns_and_the_versions(monkeypatch, tmp_path):
    monkeypatch.setenv("MLRL_CACHE_DIR", str(tmp_path))
    base = plain_parts.column_key({"seed": np.arange(2), "learner": "x"})
    assert plain_parts._cache_path(base) != plain_parts._cache_path(
        plain_parts.column_key({"seed": np.arange(2.0), "learner": "x"}))
    assert plain_parts._cache_path(base) != plain_parts._cache_path(
        plain_parts.column_key({"seeds": np.arange(2), "learner": "x"}))
    before = plain_parts._cache_path(base)
    monkeypatch.setattr(pa, "__version__", "0.0.0")
    assert plain_parts._cache_path(base) != before and before.parent == tmp_path
