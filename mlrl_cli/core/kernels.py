"""The learner's per-step rules compiled with numba, for one run at a time.

Scalar twins of `mlrl_cli.core.learner.MLRL`: every floating-point expression is written in
the same order, so the compiled loop and the numpy reference agree bit for bit (tested).
A task's compiled loop calls these; they know nothing of any task.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def layer_cells(feature_bin, layer_feature, layer_stride, layer_ncomp, offsets, cells):
    """phi_k(o) for every layer k, as absolute rows of q, from the per-feature bin indices."""
    for k in range(offsets.shape[0]):
        cell = offsets[k]
        for c in range(layer_ncomp[k]):
            cell += feature_bin[layer_feature[k, c]] * layer_stride[k, c]
        cells[k] = cell


@njit(cache=True, inline="always")
def q_values(q, run, cells, weights, bias, out):
    """Q(o, .) = b + sum_k w_k Q_k(phi_k(o), .) (eq. 12)."""
    for a in range(out.shape[0]):
        total = bias
        for k in range(cells.shape[0]):
            total = total + weights[k] * q[run, cells[k], a]
        out[a] = total


@njit(cache=True, inline="always")
def select_action(qv, epsilon, u_explore, u_choice):
    """epsilon-greedy; greedy ties broken by the floor(u_choice * n_tied)-th tied action."""
    n_actions = qv.shape[0]
    if u_explore < epsilon:
        return int(math.floor(u_choice * n_actions))
    best = qv[0]
    for a in range(1, n_actions):
        if qv[a] > best:
            best = qv[a]
    n_tied = 0
    for a in range(n_actions):
        if qv[a] == best:
            n_tied += 1
    k = int(math.floor(u_choice * n_tied))
    for a in range(n_actions):
        if qv[a] == best:
            if k == 0:
                return a
            k -= 1
    return n_actions - 1  # unreachable: u_choice < 1


@njit(cache=True, inline="always")
def td_update(q, run, cells, action, delta, step_sizes):
    """Q_k(phi_k(o), a) += alpha_k delta for every layer (eq. 13)."""
    for k in range(cells.shape[0]):
        q[run, cells[k], action] += step_sizes[k] * delta


@njit(cache=True, inline="always")
def max_value(qv):
    best = qv[0]
    for a in range(1, qv.shape[0]):
        if qv[a] > best:
            best = qv[a]
    return best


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
