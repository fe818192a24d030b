"""A part's table in Arrow, from columns: a schema of its own (one Arrow type per numpy dtype,
no pandas metadata) and arrays made from numpy's buffers, so that a capture run, whose parts
are plain columns, never imports pandas. pandas reads such a part as it reads any parquet file:
a column per field, the index a RangeIndex.

A column is an array of the table's rows or one value for every row. Plain columns (`is_plain`:
numbers, booleans and strings) are built here; any other (a dict a grid sweeps, a column
holding None) is left to pyarrow's own conversion of its values. A DataFrame (a task
that adds its own columns) is its columns, taken the same way: the same columns give the same
bytes whichever way they came.
"""
from __future__ import annotations

import numpy as np
import pyarrow as pa

Columns = dict  # a table as plain columns: {name: numpy array of its rows, or one value for all}

_INT64 = np.iinfo(np.int64)


def plain_table(table: Columns) -> pa.Table:
    """`table` in Arrow: a column per array, a single value repeated in every row; every array
    must have the table's number of rows."""
    lengths = {len(v) for v in table.values() if np.ndim(v) == 1}
    if len(lengths) != 1:
        raise ValueError(f"a part's columns must have one number of rows, not {sorted(lengths)}")
    (n_rows,) = lengths
    return pa.Table.from_arrays([column(v, n_rows) for v in table.values()], names=list(table))


def frame_columns(frame) -> Columns:
    """A DataFrame's columns as numpy arrays (strings as objects), for `plain_table`."""
    return {str(name): frame[name].to_numpy() for name in frame.columns}


def column(values, n_rows: int) -> pa.Array:
    """One column of `n_rows`: from numpy's buffers if it is plain, else by pyarrow."""
    if is_plain(values):
        return array_of(values, type_of(values), n_rows)
    return pa.array(values if np.ndim(values) == 1 else [values] * n_rows)


def is_plain(values) -> bool:
    """Whether a column (an array, or one value for every row) is numbers (ints within int64),
    booleans or strings."""
    if np.ndim(values) == 0:
        if isinstance(values, (bool, np.bool_, str)):
            return True
        if isinstance(values, (int, np.integer)):
            return _INT64.min <= values <= _INT64.max
        return isinstance(values, (float, np.floating))
    values = np.asarray(values)
    if values.dtype.kind in "biufU":
        return True
    return values.dtype == object and all(isinstance(v, str) for v in values)


def type_of(values) -> pa.DataType:
    """The Arrow type of a plain column: its numpy dtype's; a Python int int64, a float float64,
    text a string."""
    if isinstance(values, str) or np.asarray(values).dtype.kind in "UO":
        return pa.string()
    if isinstance(values, (bool, np.bool_)):
        return pa.bool_()
    if isinstance(values, int):
        return pa.int64()
    if isinstance(values, float):
        return pa.float64()
    return pa.from_numpy_dtype(np.asarray(values).dtype)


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
