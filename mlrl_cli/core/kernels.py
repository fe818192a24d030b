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


@njit(cache=True, inline="always")
def explore_action(u_choice, n_actions):
    """The exploring action of epsilon-greedy: floor(u_choice * n_actions)."""
    return int(math.floor(u_choice * n_actions))


@njit(cache=True, inline="always")
def tied_rank(u_choice, n_tied):
    """Which of the n_tied greedy actions is taken, in action order: floor(u_choice * n_tied)."""
    return int(math.floor(u_choice * n_tied))


def layer_tables(layers, features):
    """The arrays that describe the layers to the compiled loop.

    `features` lists the distinct (component, bins) pairs the task must bin each step.
    Returns (layer_feature, layer_stride, layer_ncomp, offsets), all int64.
    """
    n_layers = len(layers)
    width = max(len(layer.components) for layer in layers)
    layer_feature = np.zeros((n_layers, width), dtype=np.int64)
    layer_stride = np.zeros((n_layers, width), dtype=np.int64)
    layer_ncomp = np.zeros(n_layers, dtype=np.int64)
    offsets = np.zeros(n_layers, dtype=np.int64)
    offset = 0
    for k, layer in enumerate(layers):
        layer_ncomp[k] = len(layer.components)
        for c, (name, n, stride) in enumerate(zip(layer.components, layer.bins, layer.strides)):
            layer_feature[k, c] = features.index((name, n))
            layer_stride[k, c] = stride
        offsets[k] = offset
        offset += layer.n_cells
    return layer_feature, layer_stride, layer_ncomp, offsets


def feature_strides(layers, features) -> tuple[tuple[int, ...], ...]:
    """Each layer's stride of each of `features` (0 for a feature it does not see), so that a
    layer's cell is its offset plus sum over features of bin * stride: tuples, which a compiled
    loop takes as constants of its type (one compilation per shape, loops over them unrolled)."""
    layer_feature, layer_stride, layer_ncomp, _ = layer_tables(layers, features)
    dense = np.zeros((len(layers), len(features)), dtype=np.int64)
    for k in range(len(layers)):
        for c in range(layer_ncomp[k]):
            dense[k, layer_feature[k, c]] = layer_stride[k, c]
    return tuple(tuple(int(v) for v in row) for row in dense)
