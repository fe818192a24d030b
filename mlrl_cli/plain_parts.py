"""A part's table from plain columns, without pandas: the schema pandas gives the same columns,
so that a part has the same bytes whether it was built through pandas or not, and arrays made
from numpy's buffers (pyarrow's own conversions, pa.array and pa.scalar, import pandas to ask
whether their input is one of its objects).

The schema (pandas' metadata included) depends only on the columns' names and types and on the
versions of pandas and pyarrow installed. It is computed once, from a one-row template through
pandas, and kept in a small cache on disk keyed by all of those, so that a run whose parts are
all plain columns never imports pandas (0.3 s of every `mlrl train`'s start-up). The cache is
only a cache: a missing, unreadable or unwritable one costs that import, never a result.

    $MLRL_CACHE_DIR, else $XDG_CACHE_HOME/mlrl, else ~/.cache/mlrl (LOCALAPPDATA on Windows)
        part-schema-<digest>.arrow     one schema, as Arrow IPC bytes
"""
from __future__ import annotations

import hashlib
import importlib.metadata
import os
import sys
from pathlib import Path

import numpy as np
import pyarrow as pa

Columns = dict  # a table as plain columns: {name: numpy array of its rows, or one value for all}

_SCHEMAS: dict[tuple, pa.Schema] = {}


def cache_dir() -> Path:
    if os.environ.get("MLRL_CACHE_DIR"):
        return Path(os.environ["MLRL_CACHE_DIR"])
    if sys.platform == "win32":  # pragma: no cover
        return Path(os.environ.get("LOCALAPPDATA", Path.home())) / "mlrl" / "Cache"
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "mlrl"


def plain_table(table: Columns) -> pa.Table:
    """`table` in Arrow, with schema_of's schema: a column per array, and a single value
    repeated in every row."""
    n_rows = next(len(v) for v in table.values() if np.ndim(v) == 1)
    schema = schema_of(table)
    return pa.Table.from_arrays([array_of(v, f.type, n_rows) for f, v in zip(schema, table.values())],
                                schema=schema)


def array_of(values, type: pa.DataType, n_rows: int) -> pa.Array:
    """`values` (an array of `n_rows`, or one value for every row) as an Arrow array of `type`
    holding the same values as pa.array would: built on numpy's buffers for numbers, booleans
    and strings; through pa.array for any other type."""
    one = np.ndim(values) == 0
    if pa.types.is_string(type) or pa.types.is_large_string(type):
        items = [values] if one else values
        if all(isinstance(v, str) for v in items):
            encoded = [v.encode() for v in items]
            lengths = np.fromiter(map(len, encoded), np.int64, len(encoded))
            lengths, blob = ((np.repeat(lengths, n_rows), encoded[0] * n_rows) if one
                             else (lengths, b"".join(encoded)))
            offsets = np.zeros(n_rows + 1, np.int64 if pa.types.is_large_string(type) else np.int32)
            np.cumsum(lengths, out=offsets[1:])
            return pa.Array.from_buffers(type, n_rows, [None, pa.py_buffer(offsets),
                                                        pa.py_buffer(blob)])
    elif pa.types.is_boolean(type) or pa.types.is_integer(type) or pa.types.is_floating(type):
        dtype = bool if pa.types.is_boolean(type) else type.to_pandas_dtype()
        column = np.full(n_rows, values, dtype) if one else np.ascontiguousarray(values, dtype)
        if column.dtype == bool:
            column = np.packbits(column, bitorder="little")
        return pa.Array.from_buffers(type, n_rows, [None, pa.py_buffer(column)])
    return pa.repeat(pa.scalar(values, type=type), n_rows) if one else pa.array(values, type=type)


def column_key(table: Columns) -> tuple:
    """What the schema of `table` depends on: each column's name and dtype (for objects and
    single values, their Python types)."""
    return tuple((k, v.dtype.str, type(v[0]) if v.dtype == object else None) if np.ndim(v) == 1
                 else (k, None, type(v)) for k, v in table.items())


def schema_of(table: Columns) -> pa.Schema:
    """The schema pandas gives `table`'s columns (from memory, the disk cache, or pandas)."""
    key = column_key(table)
    if key not in _SCHEMAS:
        path = _cache_path(key)
        _SCHEMAS[key] = _read(path, key) or _write(path, _through_pandas(table))
    return _SCHEMAS[key]


def _through_pandas(table: Columns) -> pa.Schema:
    import pandas as pd

    template = pd.DataFrame({k: v[:1] if np.ndim(v) == 1 else [v] for k, v in table.items()})
    return pa.Table.from_pandas(template, preserve_index=False).schema


def _versions() -> str:
    try:
        pandas = importlib.metadata.version("pandas")
    except importlib.metadata.PackageNotFoundError:  # pragma: no cover - a dependency
        pandas = "?"
    return f"pandas {pandas}, pyarrow {pa.__version__}"


def _cache_path(key: tuple) -> Path:
    text = repr((_versions(), [(name, dtype, getattr(t, "__qualname__", t)) for name, dtype, t in key]))
    return cache_dir() / f"part-schema-{hashlib.sha256(text.encode()).hexdigest()[:20]}.arrow"


def _read(path: Path, key: tuple) -> pa.Schema | None:
    """The cached schema, if it is there, readable and names the key's columns."""
    try:
        schema = pa.ipc.read_schema(pa.py_buffer(path.read_bytes()))
    except (OSError, pa.ArrowException):
        return None
    return schema if schema.names == [name for name, _, _ in key] else None


def _write(path: Path, schema: pa.Schema) -> pa.Schema:
    """Cache `schema` at `path` (renamed into place: a reader sees all of it or nothing)."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp.write_bytes(schema.serialize().to_pybytes())
        os.replace(tmp, path)
    except OSError:  # an unwritable cache: pandas again next run, the same bytes
        try:
            tmp.unlink(missing_ok=True)
        except OSError:
            pass
    return schema
