"""The runner's learning step compiled with numba: the twin of `MLRL.cells` / `learn` / `select`
over a batch of runs (mlrl_cli.core.learner), one flat loop per run with every floating-point
expression in the reference's order, so both engines give the same bytes (tested).

The env is stepped and the observation binned outside (numpy, `Observation.bins`); these take
the bins of every feature [run, feature], the learner's tables and three named records, in the
manner of gymnax's EnvParams: `Layers` (how the layers lie in the tables, built once), `Rule`
(the learner's scalars, built once) and `Transition` (each run's step, new every call).
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from mlrl_cli.core.kernels import explore_action, layer_tables, tied_rank
from mlrl_cli.core.learner import MLRL


class Layers(NamedTuple):
    """The learner's tables (its layers' tilings, core.learner.tables; "layer" in the kernels
    below) as the kernels read them: core.kernels.layer_tables, then weights and step sizes,
    arrays [table] or [table, component]."""

    feature: np.ndarray      # [table, component]: the feature (column of `bins`) it reads
    stride: np.ndarray       # [table, component]: its row-major stride in the tiling
    ncomp: np.ndarray        # [table]: the table's number of components
    offsets: np.ndarray      # [table]: the table's first cell in `q`
    weights: np.ndarray      # [table]: w_k, its layer's (eq. 12)
    step_sizes: np.ndarray   # [table]: alpha_k / T_k (eq. 13)


class Rule(NamedTuple):
    """The learner's scalars: b (eq. 12), epsilon, gamma and whether the target is Q-learning's."""

    bias: float
    epsilon: float
    gamma: float
    q_learning: bool


class Transition(NamedTuple):
    """Every run's step, arrays [run]: r, whether o' ends the episode, the pair of uniforms
    for a', and whether the run is still in its episodes (the others are left alone)."""

    reward: np.ndarray
    terminated: np.ndarray
    u_explore: np.ndarray
    u_choice: np.ndarray
    live: np.ndarray


def layer_arrays(learner: MLRL, features: list) -> Layers:
    """The learner's tables over `features`, the distinct features binned (core/tiles.py)."""
    return Layers(*layer_tables(learner.layers, features),
                  np.array([table.weight for table in learner.tables]),
                  np.array([table.step_size for table in learner.tables]))


def rule_of(learner: MLRL) -> Rule:
    return Rule(float(learner.bias), float(learner.epsilon), float(learner.gamma),
                learner.target == "q_learning")


@njit(cache=True)
def learn_step(q, updates, bins, layers, rule, step, cells, action):
    """Every live run's step: eq. 13 on every layer from (o, a, r, o'), then a' at o' (SARSA
    before the update, Q-learning after); `cells` [run, layer] and `action` [run] become o'
    and a'. `bins` [run, feature] are o''s; `updates` counts each value's updates."""
    offsets, weights = layers.offsets, layers.weights
    bias, gamma = rule.bias, rule.gamma
    reward, terminated = step.reward, step.terminated
    n_layers, n_actions = offsets.shape[0], q.shape[2]
    nxt = np.empty(n_layers, dtype=np.int64)
    qv = np.empty(n_actions)
    for r in range(q.shape[0]):
        if not step.live[r]:
            continue
        for k in range(n_layers):
            cell = offsets[k]
            for c in range(layers.ncomp[k]):
                cell += bins[r, layers.feature[k, c]] * layers.stride[k, c]
            nxt[k] = cell
        a = action[r]
        q_now = bias
        for k in range(n_layers):
            q_now = q_now + weights[k] * q[r, cells[r, k], a]
        for b in range(n_actions):
            total = bias
            for k in range(n_layers):
                total = total + weights[k] * q[r, nxt[k], b]
            qv[b] = total
        if rule.q_learning:
            best = qv[0]
            for b in range(1, n_actions):
                if qv[b] > best:
                    best = qv[b]
            target = reward[r] if terminated[r] else reward[r] + gamma * best
        else:
            a_next = _select(qv, rule.epsilon, step.u_explore[r], step.u_choice[r])
            target = reward[r] if terminated[r] else reward[r] + gamma * qv[a_next]
        delta = target - q_now
        for k in range(n_layers):
            q[r, cells[r, k], a] += layers.step_sizes[k] * delta
            updates[r, cells[r, k], a] += 1
        if rule.q_learning:
            for b in range(n_actions):
                total = bias
                for k in range(n_layers):
                    total = total + weights[k] * q[r, nxt[k], b]
                qv[b] = total
            a_next = _select(qv, rule.epsilon, step.u_explore[r], step.u_choice[r])
        for k in range(n_layers):
            cells[r, k] = nxt[k]
        action[r] = a_next


@njit(cache=True)
def choose(q, bins, layers, rule, u_explore, u_choice, mask, cells, action):
    """The masked runs' first action of an episode at o (`bins`): `cells` and `action`."""
    offsets, weights = layers.offsets, layers.weights
    n_layers, n_actions = offsets.shape[0], q.shape[2]
    qv = np.empty(n_actions)
    for r in range(q.shape[0]):
        if not mask[r]:
            continue
        for k in range(n_layers):
            cell = offsets[k]
            for c in range(layers.ncomp[k]):
                cell += bins[r, layers.feature[k, c]] * layers.stride[k, c]
            cells[r, k] = cell
        for b in range(n_actions):
            total = rule.bias
            for k in range(n_layers):
                total = total + weights[k] * q[r, cells[r, k], b]
            qv[b] = total
        action[r] = _select(qv, rule.epsilon, u_explore[r], u_choice[r])


@njit(cache=True)
def _select(qv, epsilon, u_explore, u_choice):
    """MLRL.select for one run: explore below epsilon, else the floor(u n_tied)-th tie. Its one
    array argument is reference-counted once per decision: a few ns beside the env's step
    (microseconds), so one rule serves both kernels."""
    n_actions = qv.shape[0]
    if u_explore < epsilon:
        return explore_action(u_choice, n_actions)
    best = qv[0]
    for b in range(1, n_actions):
        if qv[b] > best:
            best = qv[b]
    n_tied = 0
    for b in range(n_actions):
        if qv[b] == best:
            n_tied += 1
    rank = tied_rank(u_choice, n_tied)
    for b in range(n_actions):
        if qv[b] == best:
            if rank == 0:
                return b
            rank -= 1
    return n_actions - 1  # unreachable: u_choice < 1



def warm_up() -> None:
    """Compile both kernels (or load them from numba's cache) for the runner's dtypes."""
    q = np.zeros((1, 2, 2))
    bins, table = np.zeros((1, 1), np.int64), np.zeros((1, 1), np.int64)
    one, zero = np.ones(1, np.int64), np.zeros(1, np.int64)
    floats, flags = np.zeros(1), np.ones(1, bool)
    cells, action = np.zeros((1, 1), np.int64), np.zeros(1, np.int64)
    layers = Layers(table, table, one, zero, floats, floats)
    for q_learning in (False, True):
        rule = Rule(0.0, 0.0, 1.0, q_learning)
        choose(q, bins, layers, rule, floats, floats, flags, cells, action)
        learn_step(q, np.zeros(q.shape, np.int64), bins, layers, rule,
                   Transition(floats, ~flags, floats, floats, flags), cells, action)
