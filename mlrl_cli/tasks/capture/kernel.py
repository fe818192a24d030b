"""The capture task and a learner fused into one compiled loop (numba), one run at a time.

Bit-for-bit twin of `mlrl_cli.tasks.capture.run.run_block_numpy` (tested): the environment's
arithmetic follows `mlrl_cli.tasks.capture.env` and `.binning`, the learner's
`mlrl_cli.core.learner.MLRL`, every floating-point expression in the same order.

The step loop is flat: its helpers take scalars only. A helper taking an array costs numba a
reference-count increment and decrement of every array argument on every call, even inlined;
in this loop that was about a third of the time (issue 12).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from mlrl_cli.core.kernels import explore_action, tied_rank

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
def _step(t, y, sign, action, z, L, T, R, delta_robot, u, sigma):
    """Rules 1-6 of the spec: returns (x', y', ydot', s', reward, trial over)."""
    d = (action - 1) * delta_robot
    ydot = sign * u + sigma * z
    y = y + ydot - d
    x = L * (1 - (t + 1) / T)
    left = x * x + y * y > L * L
    at_end = t + 1 == T
    reward = -1.0 if left else ((1.0 if abs(y) <= R else -1.0) if at_end else 0.0)
    return x, y, ydot, -sign, reward, left or at_end


@njit(cache=True, nogil=True)
def run_td_block(
    q, task, feat_comp, feat_bins, layer_feature, layer_stride, layer_ncomp, offsets,
    weights, step_sizes, bias, epsilon, gamma, q_learning,
    sign_u, noise, policy, success, steps, returns,
):
    """Run K trials of every run; q [run, cell, action] is updated in place.

    task = (L, T, R, Delta, u, sigma, ydot_max) as float64. Per step: bin the observation,
    phi_k(o) for every layer, Q(o, .) = b + sum_k w_k Q_k(phi_k(o), .) (eq. 12), epsilon-greedy
    with ties broken by u_choice, and the TD update Q_k(phi_k(o), a) += alpha_k delta (eq. 13).
    """
    L, T, R, delta_robot, u, sigma, ydot_max = (task[0], int(task[1]), task[2], task[3],
                                                task[4], task[5], task[6])
    n_layers = offsets.shape[0]
    n_features = feat_comp.shape[0]
    n_actions = q.shape[2]
    fbin = np.zeros(n_features, dtype=np.int64)
    cells = np.zeros(n_layers, dtype=np.int64)
    cells_next = np.zeros(n_layers, dtype=np.int64)
    qv = np.zeros(n_actions)
    for r in range(q.shape[0]):
        for k in range(sign_u.shape[1]):
            sign = 1.0 if sign_u[r, k] < 0.5 else -1.0
            x, y = L, 0.0
            ydot = -sign * u + sigma * noise[r, k, 0]
            total, reward, q_now = 0.0, 0.0, 0.0
            a = 0
            t = -1  # the observation o_{t+1} in hand; t = -1: the trial's first, no update yet
            while True:
                # phi_k(o_{t+1}) of every layer, from the per-feature bins
                for f in range(n_features):
                    c = feat_comp[f]
                    v = x if c == X else (y if c == Y else ydot)
                    fbin[f] = _bin(c, v, feat_bins[f], L, ydot_max)
                for j in range(n_layers):
                    cell = offsets[j]
                    for i in range(layer_ncomp[j]):
                        cell += fbin[layer_feature[j, i]] * layer_stride[j, i]
                    cells_next[j] = cell
                for b in range(n_actions):  # Q(o_{t+1}, .) (eq. 12)
                    value = bias
                    for j in range(n_layers):
                        value = value + weights[j] * q[r, cells_next[j], b]
                    qv[b] = value
                if t >= 0 and q_learning:
                    best = qv[0]
                    for b in range(1, n_actions):
                        if qv[b] > best:
                            best = qv[b]
                    delta = reward + gamma * best - q_now
                    for j in range(n_layers):
                        q[r, cells[j], a] += step_sizes[j] * delta
                    for b in range(n_actions):  # the update may have touched o_{t+1}'s cells
                        value = bias
                        for j in range(n_layers):
                            value = value + weights[j] * q[r, cells_next[j], b]
                        qv[b] = value
                # epsilon-greedy; greedy ties broken by the floor(u_choice * n_tied)-th tied
                u_explore, u_choice = policy[r, k, t + 1, 0], policy[r, k, t + 1, 1]
                if u_explore < epsilon:
                    a_next = explore_action(u_choice, n_actions)
                else:
                    best = qv[0]
                    for b in range(1, n_actions):
                        if qv[b] > best:
                            best = qv[b]
                    n_tied = 0
                    for b in range(n_actions):
                        if qv[b] == best:
                            n_tied += 1
                    rank = tied_rank(u_choice, n_tied)
                    a_next = n_actions - 1  # unreachable: u_choice < 1
                    for b in range(n_actions):
                        if qv[b] == best:
                            if rank == 0:
                                a_next = b
                                break
                            rank -= 1
                if t >= 0 and not q_learning:
                    delta = reward + gamma * qv[a_next] - q_now
                    for j in range(n_layers):
                        q[r, cells[j], a] += step_sizes[j] * delta
                a = a_next
                for j in range(n_layers):
                    cells[j] = cells_next[j]
                t += 1
                x, y, ydot, sign, reward, done = _step(t, y, sign, a, noise[r, k, t + 1],
                                                       L, T, R, delta_robot, u, sigma)
                total += reward
                q_now = bias  # Q(o_t, a_t), after any update of o_t's cells
                for j in range(n_layers):
                    q_now = q_now + weights[j] * q[r, cells[j], a]
                if done:
                    for j in range(n_layers):
                        q[r, cells[j], a] += step_sizes[j] * (reward - q_now)
                    success[r, k] = reward == 1.0
                    steps[r, k] = t + 1
                    returns[r, k] = total
                    break


@njit(cache=True, nogil=True)
def run_reference_block(task, aim_mean_step, sign_u, noise, success, steps, returns):
    """References 1 (aim_mean_step False: aim at y_t) and 2 (True: aim at y_t + s_t u)."""
    L, T, R, delta_robot, u, sigma = task[0], int(task[1]), task[2], task[3], task[4], task[5]
    half = delta_robot / 2
    for r in range(sign_u.shape[0]):
        for k in range(sign_u.shape[1]):
            sign = 1.0 if sign_u[r, k] < 0.5 else -1.0
            y, total = 0.0, 0.0
            for t in range(T):
                aim = y + sign * u if aim_mean_step else y
                a = 2 if aim > half else (0 if aim < -half else 1)
                x, y, ydot, sign, reward, done = _step(t, y, sign, a, noise[r, k, t + 1],
                                                       L, T, R, delta_robot, u, sigma)
                total += reward
                if done:
                    success[r, k] = reward == 1.0
                    steps[r, k] = t + 1
                    returns[r, k] = total
                    break


def task_vector(task) -> np.ndarray:
    """The task (a CaptureTask) as the compiled loops take it: `_step` reads it by position."""
    return np.array([task.sight_radius, task.steps_per_trial, task.capture_radius, task.robot_step,
                     task.agent_mean_step, task.agent_std, task.ydot_max], dtype=np.float64)
