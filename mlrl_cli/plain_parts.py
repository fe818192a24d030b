"""A part's table from plain columns, without pandas: the schema pandas gives the same columns,
so that a part has the same bytes whether it was built through pandas or not, and arrays made
from numpy's buffers (pyarrow's own conversions, pa.array and pa.scalar, import pandas to ask
whether their input is one of its objects).

This holds for plain columns (`is_plain`): arrays of numbers, booleans or strings, and single
numbers (within int64), booleans or strings, with no NaN (pandas writes NaN as a null). Their
schema (pandas' metadata included) depends only on the columns' names and types and on the
versions of pandas and pyarrow installed. It is computed once, from a one-row template through
pandas, and kept in a small cache on disk keyed by all of those, so that a run whose parts are
all plain columns never imports pandas (0.3 s of every `mlrl train`'s start-up). A table with
any other column (a dict a grid sweeps, a column with NaN) goes through pandas as a whole. The
cache is only a cache: a missing, unreadable or unwritable one costs that import, never a result.

    $MLRL_CACHE_DIR, else $XDG_CACHE_HOME/mlrl, else ~/.cache/mlrl (LOCALAPPDATA on Windows)
        part-schema-<digest>.arrow     one schema, as Arrow IPC bytes
"""
from __future__ import annotations

import hashlib
import importlib.metadata
import os
import sys
import threading
from pathlib import Path

import numpy as np
import pyarrow as pa

Columns = dict  # a table as plain columns: {name: numpy array of its rows, or one value for all}

_SCHEMAS: dict[tuple, pa.Schema] = {}
_INT64 = np.iinfo(np.int64)


def cache_dir() -> Path | None:
    """Where schemas are cached (None: nowhere, as for a user with no home)."""
    if os.environ.get("MLRL_CACHE_DIR"):
        return Path(os.environ["MLRL_CACHE_DIR"])
    try:
        if sys.platform == "win32":  # pragma: no cover
            return Path(os.environ.get("LOCALAPPDATA") or Path.home()) / "mlrl" / "Cache"
        return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "mlrl"
    except RuntimeError:  # no home directory to be found
        return None


def plain_table(table: Columns) -> pa.Table:
    """`table` in Arrow, as pandas would make it: a column per array, a single value repeated
    in every row; every array must have the table's number of rows."""
    lengths = {len(v) for v in table.values() if np.ndim(v) == 1}
    if len(lengths) != 1:
        raise ValueError(f"a part's columns must have one number of rows, not {sorted(lengths)}")
    (n_rows,) = lengths
    if not (n_rows and all(map(is_plain, table.values()))):
        return _through_pandas(table, n_rows)
    schema = schema_of(table)
    return pa.Table.from_arrays([array_of(v, f.type, n_rows) for f, v in zip(schema, table.values())],
                                schema=schema)


def is_plain(values) -> bool:
    """Whether a column (an array, or one value for every row) takes the same type and values
    in Arrow for every value of its kind: numbers (ints within int64), booleans or strings,
    with no NaN."""
    if np.ndim(values) == 0:
        if isinstance(values, (bool, np.bool_, str)):
            return True
        if isinstance(values, (int, np.integer)):
            return _INT64.min <= values <= _INT64.max
        return isinstance(values, (float, np.floating)) and not np.isnan(values)
    values = np.asarray(values)
    if values.dtype.kind in "biuU":
        return True
    if values.dtype.kind == "f":
        return not np.isnan(values).any()
    return values.dtype == object and all(isinstance(v, str) for v in values)


def array_of(values, type: pa.DataType, n_rows: int) -> pa.Array:
    """A plain column (`values`: an array of `n_rows`, or one value for every row) as an Arrow
    array of `type` holding the same values as pa.array would, on numpy's buffers."""
    one = np.ndim(values) == 0
    if pa.types.is_string(type) or pa.types.is_large_string(type):
        encoded = [str(v).encode() for v in ([values] if one else values)]
        lengths = np.fromiter(map(len, encoded), np.int64, len(encoded))
        lengths, blob = ((np.repeat(lengths, n_rows), encoded[0] * n_rows) if one
                         else (lengths, b"".join(encoded)))
        offsets = np.zeros(n_rows + 1, np.int64 if pa.types.is_large_string(type) else np.int32)
        np.cumsum(lengths, out=offsets[1:])
        return pa.Array.from_buffers(type, n_rows, [None, pa.py_buffer(offsets),
                                                    pa.py_buffer(blob)])
    dtype = bool if pa.types.is_boolean(type) else type.to_pandas_dtype()
    column = np.full(n_rows, values, dtype) if one else np.ascontiguousarray(values, dtype)
    if column.dtype == bool:
        column = np.packbits(column, bitorder="little")
    return pa.Array.from_buffers(type, n_rows, [None, pa.py_buffer(column)])


def column_key(table: Columns) -> tuple:
    """What the schema of a plain `table` depends on: each column's name and dtype (for
    objects and single values, their Python types)."""
    return tuple((k, v.dtype.str, type(v[0]) if v.dtype == object else None) if np.ndim(v) == 1
                 else (k, None, type(v)) for k, v in table.items())


def schema_of(table: Columns) -> pa.Schema:
    """The schema pandas gives a plain `table`'s columns (from memory, the disk cache, or
    pandas)."""
    key = column_key(table)
    if key not in _SCHEMAS:
        path = _cache_path(key)
        _SCHEMAS[key] = ((path and _read(path, key))
                         or _write(path, _through_pandas({k: v[:1] if np.ndim(v) == 1 else v
                                                          for k, v in table.items()}, 1).schema))
    return _SCHEMAS[key]


def _through_pandas(table: Columns, n_rows: int) -> pa.Table:
    import pandas as pd

    frame = pd.DataFrame({k: v if np.ndim(v) == 1 else [v] * n_rows for k, v in table.items()})
    return pa.Table.from_pandas(frame, preserve_index=False)


def _versions() -> str:
    try:
        pandas = importlib.metadata.version("pandas")
    except importlib.metadata.PackageNotFoundError:  # pragma: no cover - a dependency
        pandas = "?"
    return f"pandas {pandas}, pyarrow {pa.__version__}"


def _cache_path(key: tuple) -> Path | None:
    folder = cache_dir()
    if folder is None:
        return None
    text = repr((_versions(), [(name, dtype, t and f"{t.__module__}.{t.__qualname__}")
                               for name, dtype, t in key]))
    return folder / f"part-schema-{hashlib.sha256(text.encode()).hexdigest()[:20]}.arrow"


def _read(path: Path, key: tuple) -> pa.Schema | None:
    """The cached schema, if it is there, readable and names the key's columns."""
    try:
        schema = pa.ipc.read_schema(pa.py_buffer(path.read_bytes()))
    except (OSError, pa.ArrowException):
        return None
    return schema if schema.names == [name for name, _, _ in key] else None


def _write(path: Path | None, schema: pa.Schema) -> pa.Schema:
    """Cache `schema` at `path` (renamed into place: a reader sees all of it or nothing)."""
    if path is None:
        return schema
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{threading.get_ident()}.tmp")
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
