"""The capture task and a learner fused into one compiled loop (numba), one run at a time.

Bit-for-bit twin of `mlrl_cli.tasks.capture.run.run_block_numpy` (tested): the environment's
arithmetic follows `mlrl_cli.tasks.capture.env` and `.binning`, the learner's
`mlrl_cli.core.kernels`.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from mlrl_cli.core.kernels import layer_cells, max_value, q_values, select_action, td_update

X, Y, YDOT = 0, 1, 2  # component codes, the order of mlrl_cli.tasks.capture.config.COMPONENTS


@njit(cache=True, inline="always")
def _bin(component, value, n_bins, sight_radius, ydot_max):
    if component == X:
        raw = math.floor(value / sight_radius * n_bins)
    elif component == Y:
        raw = math.floor((value + sight_radius) / (2 * sight_radius) * n_bins)
    else:
        if n_bins == 2:
            return 1 if value >= 0 else 0
        raw = math.floor((value + ydot_max) / (2 * ydot_max) * n_bins)
    if raw < 0:
        return 0
    if raw > n_bins - 1:
        return n_bins - 1
    return int(raw)


@njit(cache=True, inline="always")
def _bin_all(x, y, ydot, feat_comp, feat_bins, sight_radius, ydot_max, out):
    for f in range(feat_comp.shape[0]):
        c = feat_comp[f]
        v = x if c == X else (y if c == Y else ydot)
        out[f] = _bin(c, v, feat_bins[f], sight_radius, ydot_max)


@njit(cache=True, inline="always")
def _step(task, t, y, sign, action, z):
    """Rules 1-6 of the spec: returns (x', y', ydot', s', reward, trial over)."""
    L, T, R, delta_robot, u, sigma = task[0], int(task[1]), task[2], task[3], task[4], task[5]
    d = (action - 1) * delta_robot
    ydot = sign * u + sigma * z
    y = y + ydot - d
    x = L * (1 - (t + 1) / T)
    left = x * x + y * y > L * L
    at_end = t + 1 == T
    reward = -1.0 if left else ((1.0 if abs(y) <= R else -1.0) if at_end else 0.0)
    return x, y, ydot, -sign, reward, left or at_end


@njit(cache=True)
def run_td_block(
    q, task, feat_comp, feat_bins, layer_feature, layer_stride, layer_ncomp, offsets,
    weights, step_sizes, bias, epsilon, gamma, q_learning,
    sign_u, noise, policy, success, steps, returns,
):
    """Run K trials of every run; q [run, cell, action] is updated in place.

    task = (L, T, R, Delta, u, sigma, ydot_max) as float64.
    """
    L, T, u, sigma, ydot_max = task[0], int(task[1]), task[4], task[5], task[6]
    n_layers = offsets.shape[0]
    n_actions = q.shape[2]
    fbin = np.zeros(feat_comp.shape[0], dtype=np.int64)
    cells = np.zeros(n_layers, dtype=np.int64)
    cells_next = np.zeros(n_layers, dtype=np.int64)
    qv = np.zeros(n_actions)
    qv_next = np.zeros(n_actions)
    for r in range(q.shape[0]):
        for k in range(sign_u.shape[1]):
            sign = 1.0 if sign_u[r, k] < 0.5 else -1.0
            x, y = L, 0.0
            ydot = -sign * u + sigma * noise[r, k, 0]
            _bin_all(x, y, ydot, feat_comp, feat_bins, L, ydot_max, fbin)
            layer_cells(fbin, layer_feature, layer_stride, layer_ncomp, offsets, cells)
            q_values(q, r, cells, weights, bias, qv)
            a = select_action(qv, epsilon, policy[r, k, 0, 0], policy[r, k, 0, 1])
            total = 0.0
            for t in range(T):
                x, y, ydot, sign, reward, done = _step(task, t, y, sign, a, noise[r, k, t + 1])
                total += reward
                q_values(q, r, cells, weights, bias, qv)
                q_now = qv[a]
                if done:
                    td_update(q, r, cells, a, reward - q_now, step_sizes)
                    success[r, k] = reward == 1.0
                    steps[r, k] = t + 1
                    returns[r, k] = total
                    break
                _bin_all(x, y, ydot, feat_comp, feat_bins, L, ydot_max, fbin)
                layer_cells(fbin, layer_feature, layer_stride, layer_ncomp, offsets, cells_next)
                q_values(q, r, cells_next, weights, bias, qv_next)
                if q_learning:
                    delta = reward + gamma * max_value(qv_next) - q_now
                    td_update(q, r, cells, a, delta, step_sizes)
                    q_values(q, r, cells_next, weights, bias, qv_next)
                    a_next = select_action(qv_next, epsilon, policy[r, k, t + 1, 0], policy[r, k, t + 1, 1])
                else:
                    a_next = select_action(qv_next, epsilon, policy[r, k, t + 1, 0], policy[r, k, t + 1, 1])
                    delta = reward + gamma * qv_next[a_next] - q_now
                    td_update(q, r, cells, a, delta, step_sizes)
                a = a_next
                for j in range(n_layers):
                    cells[j] = cells_next[j]


@njit(cache=True)
def run_reference_block(task, aim_mean_step, sign_u, noise, success, steps, returns):
    """References 1 (aim_mean_step False: aim at y_t) and 2 (True: aim at y_t + s_t u)."""
    T, u = int(task[1]), task[4]
    half = task[3] / 2
    for r in range(sign_u.shape[0]):
        for k in range(sign_u.shape[1]):
            sign = 1.0 if sign_u[r, k] < 0.5 else -1.0
            y, total = 0.0, 0.0
            for t in range(T):
                aim = y + sign * u if aim_mean_step else y
                a = 2 if aim > half else (0 if aim < -half else 1)
                x, y, ydot, sign, reward, done = _step(task, t, y, sign, a, noise[r, k, t + 1])
                total += reward
                if done:
                    success[r, k] = reward == 1.0
                    steps[r, k] = t + 1
                    returns[r, k] = total
                    break
