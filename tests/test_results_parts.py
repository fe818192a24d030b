"""A part built from plain columns is the part pandas would have written, byte for byte."""
from __future__ import annotations

import numpy as np
import pandas as pd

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
