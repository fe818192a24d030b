"""A part is the same bytes from plain columns or from a DataFrame; pandas reads it as the frame
it came from; writing one needs neither pandas nor any file outside the results folder."""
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
from mlrl_cli.plain_parts import plain_table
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


# -- without pandas: arrays from numpy's buffers, a schema of their own ---------------------------

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("values, type", [
    (np.arange(13, dtype=np.int64) * 7 - 40, pa.int64()),
    (np.array([0.5, -np.inf, 1e-300, 2.0]), pa.float64()),
    (np.arange(5, dtype=np.int32), pa.int32()),
    (np.random.default_rng(1).random(21) < 0.5, pa.bool_()),   # not a multiple of 8 bits
    (np.array(["mlrl", "", "sarsa1", "é"], dtype=object), pa.string()),
    (np.array(["a", "bc"]), pa.string()),
    ("reference2", pa.string()),
    ("", pa.string()),
    (0.15, pa.float64()),
    (np.float32(0.5), pa.float32()),
    (10, pa.int64()),
    (True, pa.bool_()),
    (np.arange(12, dtype=np.int64)[::3], pa.int64()),   # a strided view
    (np.arange(12, dtype=np.uint8), pa.uint8()),
])
def test_an_array_from_buffers_holds_what_pyarrow_would_make(values, type):
    n = len(values) if np.ndim(values) == 1 else 11
    assert plain_parts.is_plain(values) and plain_parts.type_of(values) == type
    made = plain_parts.column(values, n)
    expected = (pa.array(values, type=type) if np.ndim(values) == 1
                else pa.repeat(pa.scalar(values, type=type), n))
    made.validate(full=True)
    assert made.type == type and made.null_count == expected.null_count == 0
    assert made.equals(expected)


def test_pandas_reads_a_part_as_the_frame_it_came_from(tmp_path):
    rng = np.random.default_rng(2)
    columns = {"learner": "mlrl", "seed": np.repeat(np.arange(3), 4),
               "trial": np.tile(np.arange(4), 3), "updated": rng.random(12) < 0.5,
               "d1": rng.random(12), "task.agent_var": 0.15, "note": "x"}
    frame = pd.DataFrame({k: v if np.ndim(v) else [v] * 12 for k, v in columns.items()})
    table = plain_table(columns)
    assert table.schema.metadata is None  # a schema of its own, no pandas metadata
    pq.write_table(table, tmp_path / "part.parquet")
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "part.parquet"), frame)


def _bytes(table: pa.Table) -> bytes:
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink, compression="zstd")
    return sink.getvalue().to_pybytes()


@pytest.mark.parametrize("column", [
    {"a": 1, "b": [2, 3]},                          # a dict a grid sweeps: a struct in Arrow
    None,
    np.array([1, 2.5, 3.5, 4], dtype=object),       # not all strings: pyarrow decides
    np.array([True, None, False, True], dtype=object),
    np.array(["2026-12-13"] * 4, dtype="datetime64[s]"),
])
def test_any_other_column_is_pyarrows_conversion_and_pandas_reads_it(column, tmp_path):
    table = {"learner": "mlrl", "seed": np.arange(4), "x": column}
    assert not plain_parts.is_plain(column)
    rows = column if np.ndim(column) == 1 else [column] * 4
    assert plain_table(table).column("x").chunk(0).equals(pa.array(rows))
    pq.write_table(plain_table(table), tmp_path / "part.parquet")
    assert len(pd.read_parquet(tmp_path / "part.parquet")) == 4


def test_columns_of_different_lengths_are_refused():
    with pytest.raises(ValueError, match=r"one number of rows, not \[3, 10\]"):
        plain_table({"a": np.arange(3), "b": np.arange(10), "learner": "x"})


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


def test_a_part_of_plain_columns_is_written_without_pandas_and_nothing_outside_the_folder(tmp_path):
    home = tmp_path / "home"
    home.mkdir()
    parts = []
    for run in ("first", "second"):   # in fresh processes: the same bytes, and no pandas
        res = subprocess.run([sys.executable, "-c", WRITE_A_PART, str(tmp_path / run)],
                             env={**os.environ, "HOME": str(home), "XDG_CACHE_HOME": str(home)},
                             capture_output=True, text=True, check=True)
        assert res.stdout.split() == ["False"]
        parts.append(part_path(tmp_path / run, TRIALS, "u").read_bytes())
    assert parts[0] == parts[1]
    assert not list(home.iterdir())   # no cache
