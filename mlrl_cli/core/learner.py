"""The MLRL learner (paper, section 2.4), batched over runs, in plain numpy.

Q(o, a) = b + sum_k w_k Q_k(phi_k(o), a)                        (eq. 12, plus the bias b)
delta   = r + gamma' Q(o', a') - Q(o, a)                          (the one TD error)
Q_k(phi_k(o), a) += alpha_k delta   for every layer k             (eq. 13, alpha_k absorbing w_k)

SARSA1 and SARSA2 are the one-layer cases. The learner knows nothing of any task: a layer is
declared by the names of the observation components it sees and their numbers of bins, and is
handed the per-component bin indices. This module is the reference the tasks' compiled loops
(`tasks/capture/kernel.py`, `tasks/gymnasium/kernel.py`, built from the shared pieces of
`core/kernels.py`) are tested against, bit for bit: every floating-point expression here is
written in the same order as there.

Arrays are batch-first: `[run, ...]`. All layers of all runs live in one table
`q[run, cell, action]`, layer k owning the cells `offset_k ... offset_k + n_cells_k - 1`;
`updates`, of the same shape (int64), counts how often each value was updated (eq. 13).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from mlrl_cli.core.spec import TDLearnerConfig


@dataclass(frozen=True)
class Layer:
    """One table Q_k over the bins of its own subset of the observation."""

    components: tuple[str, ...]
    bins: tuple[int, ...]
    weight: float
    step_size: float

    @property
    def n_cells(self) -> int:
        return int(np.prod(self.bins))

    @property
    def strides(self) -> tuple[int, ...]:
        """Row-major strides: the last component varies fastest."""
        strides, acc = [], 1
        for n in reversed(self.bins):
            strides.append(acc)
            acc *= n
        return tuple(reversed(strides))

    def cell(self, bin_index: dict[tuple[str, int], np.ndarray]) -> np.ndarray:
        """phi_k(o): the layer's cell from the per-(component, bins) indices."""
        cell = np.zeros_like(next(iter(bin_index.values())), dtype=np.int64)
        for name, n, stride in zip(self.components, self.bins, self.strides):
            cell = cell + bin_index[(name, n)].astype(np.int64) * stride
        return cell


def components(layers: list[Layer]) -> dict[str, int]:
    """Every component any layer sees, with its bins, in order of first appearance (a
    component has one binning per learner: TDLearnerConfig checks it)."""
    out: dict[str, int] = {}
    for layer in layers:
        out.update(zip(layer.components, layer.bins))
    return out


def layout(layers: list[Layer]) -> list[dict]:
    """Where each layer lives in the one table: its inputs {component: bins}, weight, step
    size, first cell and number of cells (a saved agent's description of its `q`)."""
    out, offset = [], 0
    for layer in layers:
        out.append({"inputs": dict(zip(layer.components, layer.bins)), "weight": layer.weight,
                    "step_size": layer.step_size, "offset": offset, "cells": layer.n_cells})
        offset += layer.n_cells
    return out


def restore_tables(learner, q: np.ndarray, updates: np.ndarray) -> None:
    """A learner's tables set to saved ones (a continued run, a loaded agent); the shapes
    must be the learner's own."""
    if q.shape != learner.q.shape or updates.shape != learner.q.shape:
        raise ValueError(f"saved tables of shape {q.shape} do not fit this learner's "
                         f"{learner.q.shape} (another config's agent?)")
    learner.q[...] = q
    learner.updates[...] = updates


def layers_from_config(cfg: TDLearnerConfig) -> list[Layer]:
    return [
        Layer(tuple(spec.inputs), tuple(spec.inputs.values()), spec.weight, spec.step_size)
        for spec in cfg.layers
    ]


class MLRL:
    """R independent multi-layered learners stepping together.

    `select` takes the run's own uniform draws, so the caller owns the random streams:
    u_explore < epsilon explores, choosing action floor(u_choice * A); otherwise the greedy
    action, ties broken by taking the floor(u_choice * n_tied)-th tied action in index order.
    """

    def __init__(
        self,
        layers: list[Layer],
        *,
        bias: float,
        epsilon: float,
        gamma: float,
        target: Literal["sarsa", "q_learning"],
        n_runs: int,
        n_actions: int,
    ):
        self.layers = layers
        self.bias = bias
        self.epsilon = epsilon
        self.gamma = gamma
        self.target = target
        self.n_actions = n_actions
        self._bins = components(layers)
        self.offsets = np.cumsum([0] + [layer.n_cells for layer in layers])[:-1]
        self.q = np.zeros((n_runs, sum(layer.n_cells for layer in layers), n_actions))
        self.updates = np.zeros(self.q.shape, dtype=np.int64)
        self._runs = np.arange(n_runs)

    @classmethod
    def from_config(cls, cfg: TDLearnerConfig, n_runs: int, n_actions: int):
        """The learner of a config; `n_actions` comes from the task (no default: a task whose
        actions were silently cut to a default would never choose the others)."""
        return cls(
            layers_from_config(cfg),
            bias=cfg.bias,
            epsilon=cfg.epsilon,
            gamma=cfg.gamma,
            target=cfg.target,
            n_runs=n_runs,
            n_actions=n_actions,
        )

    def restore(self, q: np.ndarray, updates: np.ndarray) -> None:
        """The tables [run, cell, action] set to saved ones (restore_tables)."""
        restore_tables(self, q, updates)

    def cells(self, bin_index: dict[tuple[str, int], np.ndarray]) -> list[np.ndarray]:
        """Absolute rows of `q`, one array [run] per layer; every index is checked against its
        bins (a bin past the end would be another layer's cell)."""
        for name, n in self._bins.items():
            b = bin_index[(name, n)]
            low, high = b.min(), b.max()
            if low < 0 or high >= n:
                bad = low if low < 0 else high
                raise IndexError(f"{name}: bin {bad} is outside 0 ... {n - 1}")
        return [off + layer.cell(bin_index) for off, layer in zip(self.offsets, self.layers)]

    def q_values(self, cells: list[np.ndarray]) -> np.ndarray:
        """Q(o, .) = b + sum_k w_k Q_k(phi_k(o), .), shape [run, action] (eq. 12)."""
        total = np.full((len(self._runs), self.n_actions), self.bias)
        for layer, cell in zip(self.layers, cells):
            total = total + layer.weight * self.q[self._runs, cell]
        return total

    def select(self, q_values: np.ndarray, u_explore: np.ndarray, u_choice: np.ndarray):
        """epsilon-greedy with uniform random tie-breaking, one action per run."""
        explore = u_explore < self.epsilon
        random_action = np.floor(u_choice * self.n_actions).astype(np.int64)
        tied = q_values == q_values.max(axis=1, keepdims=True)
        n_tied = tied.sum(axis=1)
        k = np.floor(u_choice * n_tied).astype(np.int64)
        # the k-th True of each row: the first index where the running count exceeds k
        greedy = np.argmax(np.cumsum(tied, axis=1) > k[:, None], axis=1)
        return np.where(explore, random_action, greedy)

    def td_error(self, reward, q_now, q_next, discount, terminal):
        """delta = r + gamma' Q(o', a') - Q(o, a), with the target r alone at the end."""
        target = np.where(terminal, reward, reward + discount * q_next)
        return target - q_now

    def update(self, cells: list[np.ndarray], actions: np.ndarray, delta: np.ndarray, active):
        """Q_k(phi_k(o), a) += alpha_k delta for every layer, in the runs marked active (eq. 13)."""
        runs = self._runs[active]
        for layer, cell in zip(self.layers, cells):
            self.q[runs, cell[active], actions[active]] += layer.step_size * delta[active]
            self.updates[runs, cell[active], actions[active]] += 1

    def learn(self, cells, action, reward, cells_next, discount, terminal, u_next, active):
        """One step of learning: the TD error, eq. 13 on every layer, and the next action.

        SARSA chooses a' at o' with the tables as they are before the update (spec); Q-learning
        bootstraps on max_a Q(o', a) and chooses its next action after the update. `u_next` is
        the pair of uniform draws (u_explore, u_choice) for that choice, arrays [run].
        """
        q_now = self.q_values(cells)[self._runs, action]
        qv_next = self.q_values(cells_next)
        if self.target == "q_learning":
            delta = self.td_error(reward, q_now, qv_next.max(axis=1), discount, terminal)
            self.update(cells, action, delta, active)
            return self.select(self.q_values(cells_next), *u_next)
        action_next = self.select(qv_next, *u_next)
        delta = self.td_error(reward, q_now, qv_next[self._runs, action_next], discount, terminal)
        self.update(cells, action, delta, active)
        return action_next


class SingleMLRL:
    """The MLRL learner of a single run in scalar arithmetic, for tasks that decide one run at a
    time (the guiding task, once per primitive; MLRLAgent), where numpy's per-call cost on
    arrays of one element would outweigh the arithmetic. Every expression is MLRL's, in the same
    order, so it equals MLRL with n_runs=1 bit for bit (tested): Q(o, .) = b + sum_k w_k Q_k
    (eq. 12), one TD error, Q_k += alpha_k delta on every layer (eq. 13).

    A layer's cell comes from the components' bin indices, {name: index}; `q[cell, action]`
    holds all layers as MLRL's `q[0]` does. The arithmetic reads and writes `q` and `updates`
    through flat memoryviews of their buffers: a Python float in and out at the cost of a list's
    item, where indexing the arrays would make a numpy scalar each time.
    """

    def __init__(self, layers: list[Layer], *, bias: float, epsilon: float, gamma: float,
                 target: Literal["sarsa", "q_learning"], n_actions: int):
        self.layers = layers
        self.bias, self.epsilon, self.gamma, self.target = bias, epsilon, gamma, target
        self._q_learning = target == "q_learning"
        self.n_actions = n_actions
        offsets = np.cumsum([0] + [layer.n_cells for layer in layers])[:-1]
        # per layer: (offset, ((component, stride), ...))
        self._plan = [(int(off), tuple(zip(layer.components, layer.strides)))
                      for off, layer in zip(offsets, layers)]
        self._weights = tuple(layer.weight for layer in layers)
        self._steps = tuple(layer.step_size for layer in layers)
        self._bins = [dict(zip(layer.components, layer.bins)) for layer in layers]
        self.q = np.zeros((sum(layer.n_cells for layer in layers), n_actions))
        self.updates = np.zeros(self.q.shape, dtype=np.int64)
        # q.flat[cell * n_actions + action], updated in place (restore writes into the arrays),
        # and each cell's row of it
        self._q = memoryview(self.q).cast("B").cast("d")
        self._n = memoryview(self.updates).cast("B").cast("q")
        self._rows = [self._q[c * n_actions:(c + 1) * n_actions] for c in range(len(self.q))]

    @classmethod
    def from_config(cls, cfg: TDLearnerConfig, n_actions: int):
        return cls(layers_from_config(cfg), bias=cfg.bias, epsilon=cfg.epsilon, gamma=cfg.gamma,
                   target=cfg.target, n_actions=n_actions)

    def restore(self, q: np.ndarray, updates: np.ndarray) -> None:
        """The tables [cell, action] set to saved ones (restore_tables)."""
        restore_tables(self, q, updates)

    def cells(self, bin_index: dict[str, int]) -> list[int]:
        """Absolute rows of `q`, one per layer; every index is checked against its bins."""
        out = []
        for (off, parts), bins in zip(self._plan, self._bins):
            cell = off
            for name, stride in parts:
                b = bin_index[name]
                if not 0 <= b < bins[name]:
                    raise IndexError(f"{name}: bin {b} is outside 0 ... {bins[name] - 1}")
                cell += b * stride
            out.append(cell)
        return out

    def q_values(self, cells: list[int]) -> list[float]:
        """b + sum_k w_k Q_k(cell_k, a) for every action a, the layers added in order."""
        rows, w = self._rows, self._weights
        if len(cells) == 2:      # two layers: one pass, each value added as the loop below adds it
            w_0, w_1 = w
            return [self.bias + w_0 * v_0 + w_1 * v_1
                    for v_0, v_1 in zip(rows[cells[0]], rows[cells[1]])]
        out = [self.bias + w[0] * v for v in rows[cells[0]]]
        for k in range(1, len(cells)):
            w_k = w[k]
            out = [total + w_k * v for total, v in zip(out, rows[cells[k]])]
        return out

    def select(self, q_values: list[float], u_explore: float, u_choice: float,
               epsilon: float | None = None) -> int:
        """MLRL.select for one run: explore below epsilon (this decision's if given, else the
        learner's), else the floor(u n_tied)-th tie."""
        if u_explore < (self.epsilon if epsilon is None else epsilon):
            return int(math.floor(u_choice * self.n_actions))
        best = max(q_values)
        if q_values.count(best) == 1:     # no tie: the floor(u)-th of one is that one
            return q_values.index(best)
        tied = [a for a, v in enumerate(q_values) if v == best]
        return tied[int(math.floor(u_choice * len(tied)))]

    def greedy_lowest(self, q_values: list[float]) -> int:
        """The greedy action, ties toward the lowest index (np.argmax's rule, as evaluations
        and snapshots take it), without a draw."""
        return q_values.index(max(q_values))

    def learn(self, cells: list[int], action: int, reward: float, cells_next: list[int],
              discount: float, terminal: bool, u_next: tuple[float, float]) -> int:
        """MLRL.learn for one run: the TD error, eq. 13 on every layer, the next action (one
        function: a call per piece would cost more than its arithmetic)."""
        q, n, w, layers = self._q, self.n_actions, self._weights, len(cells)
        # one and two layers (the common cases) spelled out: a loop over layers would cost
        # more than their arithmetic; every sum and update is the loop's, in its order
        if layers == 1:
            i = cells[0] * n + action
            q_now = self.bias + w[0] * q[i]
        elif layers == 2:
            i, j = cells[0] * n + action, cells[1] * n + action
            q_now = self.bias + w[0] * q[i] + w[1] * q[j]
        else:
            q_now = self.bias
            for w_k, c in zip(w, cells):
                q_now = q_now + w_k * q[c * n + action]
        qv_next = self.q_values(cells_next)
        if self._q_learning:
            delta = (reward if terminal else reward + discount * max(qv_next)) - q_now
        else:
            action_next = self.select(qv_next, *u_next)
            delta = (reward if terminal else reward + discount * qv_next[action_next]) - q_now
        updates, steps = self._n, self._steps          # eq. 13 on every layer
        if layers == 1:
            q[i] += steps[0] * delta
            updates[i] += 1
        elif layers == 2:
            q[i] += steps[0] * delta
            updates[i] += 1
            q[j] += steps[1] * delta
            updates[j] += 1
        else:
            for step, c in zip(steps, cells):
                i = c * n + action
                q[i] += step * delta
                updates[i] += 1
        if self._q_learning:      # on Q(o', .) after the update, which changed it only if
            # a layer's cell is the same at o and o' (else the values are qv_next's, bit for bit)
            if (cells[0] == cells_next[0] if layers == 1
                    else any(c == c_next for c, c_next in zip(cells, cells_next))):
                qv_next = self.q_values(cells_next)
            action_next = self.select(qv_next, *u_next)
        return action_next
