"""The capture task and a learner fused into one compiled loop (numba), one run at a time.

Bit-for-bit twin of `mlrl_cli.tasks.capture.run.run_block_numpy` (tested): the environment's
arithmetic follows `mlrl_cli.tasks.capture.env` and `.binning`; the learner is the compiled rule
of `mlrl_cli.core.kernels` (the twin of `mlrl_cli.core.learner.MLRL`), called from the loop.

Parameters travel as named tuples: the task's numbers (`TaskParams`), the learner's layout and
constants (`TDLayout`), a block's draws (`streams.Draws`) and the outcomes it fills
(`tasks.unit.Outcomes`); numba passes a named tuple's fields as it would separate arguments.

The layers' layout is part of the kernel's type (tuples), and so is the target (the rule's
type: no branch on it per step); what depends on the step alone (x and its bins) is tabled once
per call. The rule's steps (core.kernels' table_cells, q_value(s), select, td_error,
td_update) are called one by one in the loop's body, in core.kernels.learn_one_step's order,
rather than learn_one_step itself: inlined, a function's array parameters (q, updates, cells,
qv) become copies of the loop's variables, which numba (0.68) increfs where the inlined body
begins and decrefs where it ends, at every step, its reference-count pruning stopped by the
loops between. Measured 2026-12-23: 5 increfs and 4 decrefs more a step in the loop's LLVM IR,
a step a fifth to a third slower (benchmarks/bench_core.py's kernel, 42-52 ns against 52-70;
a bare learning loop 27 ns against 39-56); called without inlining, a third slower still. The
pieces called here take scalars and the loop's own arrays, one level deep, and cost nothing
against the loop of before. With traces, `learn` is called whole: the traces cost more.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from mlrl_cli.core.kernels import (NoTraceRule, QLearning, Sarsa, Step, Tables, TraceRule,
                                   begin, best_value, choose, learn, learn_last, q_learning,
                                   q_value, q_values, select, table_cells, td_error, td_update,
                                   traced, traces_of)

X, Y, YDOT = 0, 1, 2  # component codes, the order of mlrl_cli.tasks.capture.config.COMPONENTS


class TaskParams(NamedTuple):
    """A CaptureTask's numbers as the compiled loops read them (`task_params`)."""

    sight_radius: float      # L
    steps: int               # T, steps per trial
    capture_radius: float    # R
    robot_step: float        # Delta
    mean_step: float         # u, the agent's mean step
    std: float               # sigma, the standard deviation of the agent's step
    ydot_max: float          # the range of ydot's bins


class TDLayout(NamedTuple):
    """What run_td_block takes of a learner (`run.td_layout`): its features (the components
    its tables read, as codes X, Y, YDOT, their bins and their tilings' displacements,
    mlrl_cli/core/tiles.py), then its tables and scalars as the compiled rule reads them
    (core.kernels.Tables, Sarsa or QLearning). The per-feature fields are tuples, as Tables'
    are: numba compiles the loop once per number of tables and of features, with the loops
    over them unrolled and their parameters in registers (about a fifth of the time, against
    arrays of a layout read at run time)."""

    components: tuple        # [feature] component code
    bins: tuple              # [feature] its number of bins
    shifts: tuple            # [feature] its tiling's displacement d (0.0: one tiling)
    tiles: tuple             # [feature] its indices: bins, or bins + 1 (an offset tiling)
    tables: Tables           # the learner's tables (a layer's tiling each)
    rule: Sarsa | QLearning  # b, epsilon, gamma; the target by its type
    trace: TraceRule | NoTraceRule   # its traces (NoTraceRule: lambda = 0), by type too


def task_params(task) -> TaskParams:
    """The task (a CaptureTask) as the compiled loops take it."""
    return TaskParams(float(task.sight_radius), int(task.steps_per_trial),
                      float(task.capture_radius), float(task.robot_step),
                      float(task.agent_mean_step), float(task.agent_std), float(task.ydot_max))


@njit(cache=True, inline="always")
def _bin(component, value, n_bins, shift, tiles, sight_radius, ydot_max):
    """binning.Binning.index of one value: floor(raw + shift), clamped to the `tiles` indices
    (shift 0.0 and tiles n_bins: one tiling, where x + 0.0 is x). For the raw values left after
    the clamps, 0 <= raw < tiles, int() (a truncation) is that floor. ydot's sign (2 bins) is
    of one tiling only (the config's check)."""
    if component == X:
        raw = value / sight_radius * n_bins + shift
    elif component == Y:
        raw = (value + sight_radius) / (2 * sight_radius) * n_bins + shift
    else:
        if n_bins == 2:
            return 1 if value >= 0 else 0
        raw = (value + ydot_max) / (2 * ydot_max) * n_bins + shift
    if raw < 0:
        return 0
    if raw >= tiles:
        return tiles - 1
    return int(raw)


@njit(cache=True, inline="always")
def capture_step(t, y, sign, action, z, p):
    """Rules 1-6 of the spec in task p (TaskParams): returns (x', y', ydot', s', reward, trial
    over)."""
    L, T, R = p.sight_radius, p.steps, p.capture_radius
    d = -p.robot_step if action == 0 else (0.0 if action == 1 else p.robot_step)  # (a - 1) Delta
    ydot = sign * p.mean_step + p.std * z
    y = y + ydot - d
    x = L * (1 - (t + 1) / T)
    left = x * x + y * y > L * L
    at_end = t + 1 == T
    reward = -1.0 if left else ((1.0 if abs(y) <= R else -1.0) if at_end else 0.0)
    return x, y, ydot, -sign, reward, left or at_end


@njit(cache=True, inline="always")
def end_trial(out, r, k, reward, t, total):
    """Trial k of run r ended at step t with this last reward and return: into out (Outcomes).
    Once a trial, so its arrays' reference counts cost nothing worth a flat copy."""
    out.success[r, k] = reward == 1.0
    out.steps[r, k] = t + 1
    out.returns[r, k] = total


@njit(cache=True, nogil=True)
def run_td_block(q, updates, p, layout, draws, out, traces):
    """Run K trials of every run; q [run, cell, action] (three actions) is updated in place,
    and updates (int64, the same shape) counts the updates of each of its values; `traces`
    (core.kernels.TraceArrays) holds each run's traces if the learner has them.

    p: the task (TaskParams); layout: the learner (TDLayout); draws: the block's (streams.Draws);
    out: the outcomes it fills (Outcomes). Per step: bin the observation, then the learner's
    compiled rule (core.kernels: phi_k(o) of every layer, Q = b + sum_k w_k Q_k (eq. 12),
    epsilon-greedy with ties broken by u_choice, the TD update of every layer (eq. 13)).
    """
    L, T, u, sigma, ydot_max = p.sight_radius, p.steps, p.mean_step, p.std, p.ydot_max
    feat_comp, feat_bins = layout.components, layout.bins
    feat_shift, feat_tiles = layout.shifts, layout.tiles
    tables, rule = layout.tables, layout.rule
    sign_u, noise, policy = draws.sign_u, draws.noise, draws.policy
    n_tables = len(tables.offsets)
    n_features = len(feat_comp)
    if q.shape[2] != 3:
        raise ValueError("run_td_block: the capture task has three actions")
    xs = np.empty(T + 1)  # x of the observation o_s: L at s = 0, then capture_step's
    xs[0] = L
    for t in range(T):
        xs[t + 1] = L * (1 - (t + 1) / T)
    x_bins = np.zeros((T + 1, n_features), dtype=np.int64)
    for f in range(n_features):
        if feat_comp[f] == X:
            for s in range(T + 1):
                x_bins[s, f] = _bin(X, xs[s], feat_bins[f], feat_shift[f], feat_tiles[f], L,
                                    ydot_max)
    fbin = np.zeros(n_features, dtype=np.int64)
    cells = np.zeros(n_tables, dtype=np.int64)
    cells_next = np.zeros(n_tables, dtype=np.int64)
    qv = np.zeros(3)
    for r in range(q.shape[0]):
        qr, nr = q[r], updates[r]
        run_traces = traces_of(layout.trace, traces, r)
        for k in range(sign_u.shape[1]):
            sign = 1.0 if sign_u[r, k] < 0.5 else -1.0
            y = 0.0
            ydot = -sign * u + sigma * noise[r, k, 0]
            total, reward = 0.0, 0.0
            a = 0
            t = 0  # the observation o_t in hand
            while True:
                for f in range(n_features):   # o_t's bins
                    c = feat_comp[f]
                    if c == X:
                        fbin[f] = x_bins[t, f]
                    else:
                        fbin[f] = _bin(c, y if c == Y else ydot, feat_bins[f], feat_shift[f],
                                       feat_tiles[f], L, ydot_max)
                u_explore, u_choice = policy[r, k, t, 0], policy[r, k, t, 1]
                if t == 0:
                    table_cells(tables, fbin, cells)
                    a = begin(qr, tables, rule, cells, qv, u_explore, u_choice, run_traces)
                elif traced(run_traces):    # learn whole: its cost is the traces' anyway
                    table_cells(tables, fbin, cells_next)
                    a = learn(qr, nr, tables, rule, cells, a,
                              Step(reward, rule.gamma, False, u_explore, u_choice), cells_next,
                              qv, run_traces)
                    for j in range(n_tables):
                        cells[j] = cells_next[j]
                else:
                    table_cells(tables, fbin, cells_next)
                    # core.kernels.learn_one_step, its calls in this loop's own body (the
                    # module's docstring: inlined whole, it costs a fifth more a step)
                    q_now = q_value(qr, tables, rule.bias, cells, a)
                    q_values(qr, tables, rule.bias, cells_next, qv)
                    if q_learning(rule):
                        delta = td_error(reward, rule.gamma, best_value(qv), q_now, False)
                        td_update(qr, nr, tables, cells, a, delta)
                        a = choose(qr, tables, rule, cells_next, qv, u_explore, u_choice)
                    else:
                        a_next = select(qv, rule.epsilon, u_explore, u_choice)
                        delta = td_error(reward, rule.gamma, qv[a_next], q_now, False)
                        td_update(qr, nr, tables, cells, a, delta)
                        a = a_next
                    for j in range(n_tables):
                        cells[j] = cells_next[j]
                x, y, ydot, sign, reward, done = capture_step(t, y, sign, a, noise[r, k, t + 1], p)
                total += reward
                if done:
                    learn_last(qr, nr, tables, rule, cells, a, reward, run_traces)
                    end_trial(out, r, k, reward, t, total)
                    break
                t += 1


@njit(cache=True, nogil=True)
def run_reference_block(p, aim_mean_step, draws, out):
    """References 1 (aim_mean_step False: aim at y_t) and 2 (True: aim at y_t + s_t u), in task
    p (TaskParams), on a block of draws (streams.Draws), filling out (Outcomes)."""
    T, u = p.steps, p.mean_step
    half = p.robot_step / 2
    sign_u, noise = draws.sign_u, draws.noise
    for r in range(sign_u.shape[0]):
        for k in range(sign_u.shape[1]):
            sign = 1.0 if sign_u[r, k] < 0.5 else -1.0
            y, total = 0.0, 0.0
            for t in range(T):
                aim = y + sign * u if aim_mean_step else y
                a = 2 if aim > half else (0 if aim < -half else 1)
                x, y, ydot, sign, reward, done = capture_step(t, y, sign, a, noise[r, k, t + 1], p)
                total += reward
                if done:
                    end_trial(out, r, k, reward, t, total)
                    break
