"""The capture task and a learner fused into one compiled loop (numba), one run at a time.

Bit-for-bit twin of `mlrl_cli.tasks.capture.run.run_block_numpy` (tested): the environment's
arithmetic follows `mlrl_cli.tasks.capture.env` and `.binning`, the learner's
`mlrl_cli.core.learner.MLRL`, every floating-point expression in the same order.

The step loop is flat: its helpers take scalars only. A helper taking an array costs numba a
reference-count increment and decrement of every array argument on every call, even inlined;
in this loop that was about a third of the time (issue 12). The layers' layout is part of the
kernel's type (tuples), what depends on the step alone (x and its bins) is tabled once per
call, and the action is chosen by selects over three scalar Q values, with every tie-breaking
rank the draw allows computed before they are known.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from mlrl_cli.core.kernels import explore_action, tied_rank

X, Y, YDOT = 0, 1, 2  # component codes, the order of mlrl_cli.tasks.capture.config.COMPONENTS


@njit(cache=True, inline="always")
def _bin(component, value, n_bins, sight_radius, ydot_max):
    """binning.Binning.index of one value: floor(raw), clamped to the bins. For the raw values
    left after the clamps, 0 <= raw < n_bins, int() (a truncation) is that floor."""
    if component == X:
        raw = value / sight_radius * n_bins
    elif component == Y:
        raw = (value + sight_radius) / (2 * sight_radius) * n_bins
    else:
        if n_bins == 2:
            return 1 if value >= 0 else 0
        raw = (value + ydot_max) / (2 * ydot_max) * n_bins
    if raw < 0:
        return 0
    if raw >= n_bins:
        return n_bins - 1
    return int(raw)


@njit(cache=True, inline="always")
def _step(t, y, sign, action, z, L, T, R, delta_robot, u, sigma):
    """Rules 1-6 of the spec: returns (x', y', ydot', s', reward, trial over)."""
    d = -delta_robot if action == 0 else (0.0 if action == 1 else delta_robot)  # (a - 1) Delta
    ydot = sign * u + sigma * z
    y = y + ydot - d
    x = L * (1 - (t + 1) / T)
    left = x * x + y * y > L * L
    at_end = t + 1 == T
    reward = -1.0 if left else ((1.0 if abs(y) <= R else -1.0) if at_end else 0.0)
    return x, y, ydot, -sign, reward, left or at_end


@njit(cache=True, nogil=True)
def run_td_block(
    q, updates, task, feat_comp, feat_bins, strides, offsets, weights, step_sizes, bias, epsilon, gamma,
    q_learning, sign_u, noise, policy, success, steps, returns,
):
    """Run K trials of every run; q [run, cell, action] (three actions) is updated in place,
    and updates (int64, the same shape) counts the updates of each of its values.

    task = (L, T, R, Delta, u, sigma, ydot_max) as float64. Per step: bin the observation,
    phi_k(o) for every layer, Q(o, .) = b + sum_k w_k Q_k(phi_k(o), .) (eq. 12), epsilon-greedy
    with ties broken by u_choice, and the TD update Q_k(phi_k(o), a) += alpha_k delta (eq. 13).

    The layers come as tuples (`run._compiled_arguments`; `strides[j][f]`: layer j's stride of
    feature f, 0 if it does not see it): numba compiles the loop once per number of layers and
    of features, with the loops over them unrolled and their parameters in registers (about a
    fifth of the time, against arrays of a layout read at run time).
    """
    L, T, R, delta_robot, u, sigma, ydot_max = (task[0], int(task[1]), task[2], task[3],
                                                task[4], task[5], task[6])
    n_layers = len(offsets)
    n_features = len(feat_comp)
    if q.shape[2] != 3:
        raise ValueError("run_td_block: the capture task has three actions")
    xs = np.empty(T + 1)  # x of the observation o_s: L at s = 0, then _step's
    xs[0] = L
    for t in range(T):
        xs[t + 1] = L * (1 - (t + 1) / T)
    x_bins = np.zeros((T + 1, n_features), dtype=np.int64)
    for f in range(n_features):
        if feat_comp[f] == X:
            for s in range(T + 1):
                x_bins[s, f] = _bin(X, xs[s], feat_bins[f], L, ydot_max)
    fbin = np.zeros(n_features, dtype=np.int64)
    cells = np.zeros(n_layers, dtype=np.int64)
    cells_next = np.zeros(n_layers, dtype=np.int64)
    for r in range(q.shape[0]):
        qr, nr = q[r], updates[r]
        for k in range(sign_u.shape[1]):
            sign = 1.0 if sign_u[r, k] < 0.5 else -1.0
            y = 0.0
            ydot = -sign * u + sigma * noise[r, k, 0]
            total, reward, q_now = 0.0, 0.0, 0.0
            a = 0
            t = -1  # the observation o_{t+1} in hand; t = -1: the trial's first, no update yet
            while True:
                # phi_k(o_{t+1}) of every layer, from the per-feature bins
                for f in range(n_features):
                    c = feat_comp[f]
                    if c == X:
                        fbin[f] = x_bins[t + 1, f]
                    else:
                        fbin[f] = _bin(c, y if c == Y else ydot, feat_bins[f], L, ydot_max)
                q0, q1, q2 = bias, bias, bias  # Q(o_{t+1}, .) (eq. 12)
                for j in range(n_layers):
                    cell = offsets[j]
                    for f in range(n_features):
                        cell += fbin[f] * strides[j][f]
                    cells_next[j] = cell
                    w = weights[j]
                    q0 = q0 + w * qr[cell, 0]
                    q1 = q1 + w * qr[cell, 1]
                    q2 = q2 + w * qr[cell, 2]
                if t >= 0 and q_learning:
                    best = q1 if q1 > q0 else q0
                    best = q2 if q2 > best else best
                    delta = reward + gamma * best - q_now
                    for j in range(n_layers):
                        qr[cells[j], a] += step_sizes[j] * delta
                        nr[cells[j], a] += 1
                    q0, q1, q2 = bias, bias, bias  # the update may have touched o_{t+1}'s cells
                    for j in range(n_layers):
                        cell, w = cells_next[j], weights[j]
                        q0 = q0 + w * qr[cell, 0]
                        q1 = q1 + w * qr[cell, 1]
                        q2 = q2 + w * qr[cell, 2]
                # epsilon-greedy; greedy ties broken by the floor(u_choice * n_tied)-th tied.
                # Selects, not branches, and every rank the draw can give computed before the
                # Q values arrive: only comparisons stand between Q and the action
                u_explore, u_choice = policy[r, k, t + 1, 0], policy[r, k, t + 1, 1]
                rank2, rank3 = tied_rank(u_choice, 2), tied_rank(u_choice, 3)
                best = q1 if q1 > q0 else q0
                best = q2 if q2 > best else best
                e0, e1, e2 = q0 == best, q1 == best, q2 == best
                # n_tied = e0 + e1 + e2 (rank 0 when one is tied; when that one is action 2 the
                # rank-th tied is 2 whatever rank says)
                rank = (rank3 if e2 else rank2) if e0 and e1 else (rank2 if e2 else 0)
                # the rank-th tied action: action 1 is it when rank counts the ties before it
                greedy = 0 if e0 and rank == 0 else (1 if e1 and rank == int(e0) else 2)
                a_next = explore_action(u_choice, 3) if u_explore < epsilon else greedy
                if t >= 0 and not q_learning:
                    q_next = q0 if a_next == 0 else (q1 if a_next == 1 else q2)
                    delta = reward + gamma * q_next - q_now
                    for j in range(n_layers):
                        qr[cells[j], a] += step_sizes[j] * delta
                        nr[cells[j], a] += 1
                a = a_next
                for j in range(n_layers):
                    cells[j] = cells_next[j]
                t += 1
                x, y, ydot, sign, reward, done = _step(t, y, sign, a, noise[r, k, t + 1],
                                                       L, T, R, delta_robot, u, sigma)
                total += reward
                q_now = bias  # Q(o_t, a_t), after any update of o_t's cells
                for j in range(n_layers):
                    q_now = q_now + weights[j] * qr[cells[j], a]
                if done:
                    for j in range(n_layers):
                        qr[cells[j], a] += step_sizes[j] * (reward - q_now)
                        nr[cells[j], a] += 1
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
