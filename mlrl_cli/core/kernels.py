"""The learner's compiled pieces (numba) that any task's fused loop shares.

A task's compiled loop steps the learner flat, in its own body (see
`mlrl_cli.tasks.capture.kernel`): helpers called per step take scalars only, since numba
reference-counts every array argument of every call, inlined or not. What is left here: the
scalar rules of action selection and the tables that lay the layers out for such a loop. They
twin `mlrl_cli.core.learner.MLRL` (same expressions, same order; tested through the task) and
know nothing of any task.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from mlrl_cli.core.learner import tables


@njit(cache=True, inline="always")
def explore_action(u_choice, n_actions):
    """The exploring action of epsilon-greedy: floor(u_choice * n_actions)."""
    return int(math.floor(u_choice * n_actions))


@njit(cache=True, inline="always")
def tied_rank(u_choice, n_tied):
    """Which of the n_tied greedy actions is taken, in action order: floor(u_choice * n_tied)."""
    return int(math.floor(u_choice * n_tied))


def layer_tables(layers, features):
    """The arrays that describe the learner's tables (its layers' tilings, core.learner.tables)
    to the compiled loop.

    `features` lists the distinct features (core/tiles.py) the task must bin each step.
    Returns (table_feature, table_stride, table_ncomp, offsets), all int64, [table, component]
    and [table].
    """
    all_tables = tables(layers)
    n_tables = len(all_tables)
    width = max(len(table.features) for table in all_tables)
    table_feature = np.zeros((n_tables, width), dtype=np.int64)
    table_stride = np.zeros((n_tables, width), dtype=np.int64)
    table_ncomp = np.zeros(n_tables, dtype=np.int64)
    offsets = np.zeros(n_tables, dtype=np.int64)
    for k, table in enumerate(all_tables):
        table_ncomp[k] = len(table.features)
        for c, (feature, stride) in enumerate(zip(table.features, table.strides)):
            table_feature[k, c] = features.index(feature)
            table_stride[k, c] = stride
        offsets[k] = table.offset
    return table_feature, table_stride, table_ncomp, offsets


def feature_strides(layers, features) -> tuple[tuple[int, ...], ...]:
    """Each table's stride of each of `features` (0 for a feature it does not read), so that a
    table's cell is its offset plus sum over features of bin * stride: tuples, which a compiled
    loop takes as constants of its type (one compilation per shape, loops over them unrolled)."""
    table_feature, table_stride, table_ncomp, _ = layer_tables(layers, features)
    dense = np.zeros((len(table_ncomp), len(features)), dtype=np.int64)
    for k in range(len(table_ncomp)):
        for c in range(table_ncomp[k]):
            dense[k, table_feature[k, c]] = table_stride[k, c]
    return tuple(tuple(int(v) for v in row) for row in dense)
