"""Reading a results folder; every problem with it is one line naming the file."""
from __future__ import annotations

from pathlib import Path

import json

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import yaml

from mlrl_cli.config import ConfigError


class ResultsError(ConfigError):
    """A results folder that is missing, incomplete or corrupt."""


def read_dataset(folder: Path, name: str, columns: list[str] | None = None,
                 filters=None) -> pd.DataFrame:
    """A results dataset as one table; `filters` (pyarrow's DNF form) drop rows while reading."""
    path = Path(folder) / name
    if not path.exists():
        raise ResultsError(f"{path}: missing (is {folder} an mlrl results folder?)")
    parts = sorted(path.glob("part-*.parquet")) if path.is_dir() else [path]
    if not parts:
        raise ResultsError(f"{path}: no result parts in it")
    tables = []
    for part in parts:
        try:
            # learner as a dictionary column: 10M rows of a handful of names cost bytes, not GB
            tables.append(pq.read_table(part, columns=columns, read_dictionary=["learner"],
                                        filters=filters))
        except (pa.ArrowException, OSError) as e:
            raise ResultsError(f"{part}: corrupt or unreadable parquet ({str(e).splitlines()[0]})") from None
    try:
        table = pa.concat_tables(tables, promote_options="default")
        del tables
        # free each Arrow column as it is converted: peak memory one copy, not two
        return table.to_pandas(split_blocks=True, self_destruct=True)
    except pa.ArrowException as e:
        raise ResultsError(f"{path}: parts do not fit together ({str(e).splitlines()[0]})") from None


def read_config(folder: Path) -> dict:
    path = Path(folder) / "config.yaml"
    if not path.is_file():
        raise ResultsError(f"{path}: missing (is {folder} an mlrl results folder?)")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError:
        raise ResultsError(f"{path}: malformed YAML") from None
    if not isinstance(data, dict):
        raise ResultsError(f"{path}: expected a mapping")
    return data


def read_predictor_fit(folder: Path) -> dict | None:
    """predictor.json (the guiding predictor's fit, written by mlrl train), None if absent."""
    path = Path(folder) / "predictor.json"
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text())
    except (json.JSONDecodeError, OSError):
        raise ResultsError(f"{path}: corrupt (not JSON)") from None
    if not isinstance(data, dict):
        raise ResultsError(f"{path}: expected a mapping")
    return data
