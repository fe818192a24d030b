"""The MLRL learner (paper, section 2.4), batched over runs, in plain numpy.

Q(o, a) = b + sum_k w_k Q_k(o, a)                                (eq. 12, plus the bias b)
delta   = r + gamma' Q(o', a') - Q(o, a)                          (the one TD error)
Q_k(phi_k(o), a) += alpha_k delta   for every layer k             (eq. 13, alpha_k absorbing w_k)

A layer of one tiling (the paper's) is one table, Q_k(o, a) = Q_k(phi_k(o), a). A layer of T_k
offset tilings (tile coding, Sutton & Barto 9.5.4; `core/tiles.py` says how each is displaced)
is T_k tables, one per tiling t, and its value is the sum of the cells its tilings pick:

Q_k(o, a) = sum_t Q_kt(phi_kt(o), a)
Q_kt(phi_kt(o), a) += (alpha_k / T_k) delta   for every tiling t of every layer k

the semi-gradient update of a linear function of the tilings' binary features, all layers by
the one delta. In floating point Q(o, a) is summed table by table, layers in order and a
layer's tilings in order: b + w_1 Q_10 + w_1 Q_11 + ... + w_2 Q_20 + ... (T_k = 1: eq. 12's sum,
bit for bit).

With eligibility traces (Sutton & Barto 2nd ed., ch. 12; trace_decay lambda > 0), every layer
keeps e_kt(x, a), 0 at a trial's start, and a step of TD error delta (the same delta) is:

e_kt(phi_kt(o), a) = 1 (replacing) or e_kt(phi_kt(o), a) + 1 (accumulating)  for every table
Q_kt(x, a) += (alpha_k / T_k) delta e_kt(x, a)   for every traced (x, a) of every table
e_kt = gamma' lambda e_kt   (SARSA; Q-learning too if a' is greedy, else e_kt = 0: Watkins)

with a trace at or below `trace_threshold` cut to 0 (core/kernels.py keeps only the cells
above it). Only the action taken's cells are marked: the other actions' traces of those cells
decay, as the traces of Sutton & Barto's binary features of state and action do (their
Fig. 12.10's learner). lambda = 0 is the one-step rule above, taken as before.

SARSA1 and SARSA2 are the one-layer cases. The learner knows nothing of any task: a layer is
declared by the names of the observation components it sees and their numbers of bins, and is
handed the per-component bin indices. This module is the readable statement of the rule; its
one compiled twin is `core/kernels.py`, which every task's compiled loop
(`tasks/capture/kernel.py`, `tasks/gymnasium/kernel.py`) and the one-run learner
(`core/single.py`) call, tested against this bit for bit: every floating-point expression here
is written in the same order as there.

Arrays are batch-first: `[run, ...]`. All layers of all runs live in one table
`q[run, cell, action]`, layer k owning the cells `offset_k ... offset_k + n_cells_k - 1`;
`updates`, of the same shape (int64), counts how often each value was updated (eq. 13). Within
a layer, tiling t owns the cells from t * cells_per_tiling on, row-major over its components'
tiles (the last fastest): bins_i a component for one tiling (cells_per_tiling = prod bins_i,
the paper's layer), bins_i + 1 for T_k > 1 (cells_per_tiling = prod (bins_i + 1)); n_cells_k =
T_k * cells_per_tiling.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, NamedTuple

import numpy as np

from mlrl_cli.core.spec import TDLearnerConfig
from mlrl_cli.core.tiles import Feature, tiles as feature_tiles, tiling_features


@dataclass(frozen=True)
class Layer:
    """One layer Q_k over the bins of its own subset of the observation: one table per tiling."""

    components: tuple[str, ...]
    bins: tuple[int, ...]
    weight: float
    step_size: float
    tilings: int = 1

    @property
    def tiles(self) -> tuple[int, ...]:
        """Each component's tiles in one tiling: its bins, one more for offset tilings."""
        return self.bins if self.tilings == 1 else tuple(n + 1 for n in self.bins)

    @property
    def cells_per_tiling(self) -> int:
        return int(np.prod(self.tiles))

    @property
    def n_cells(self) -> int:
        return self.tilings * self.cells_per_tiling

    @property
    def strides(self) -> tuple[int, ...]:
        """Row-major strides within a tiling: the last component varies fastest."""
        strides, acc = [], 1
        for n in reversed(self.tiles):
            strides.append(acc)
            acc *= n
        return tuple(reversed(strides))

    def features(self, tiling: int = 0) -> tuple[Feature, ...]:
        """The features (core/tiles.py) tiling `tiling` reads, in the layer's order."""
        return tiling_features(self.components, self.bins, self.tilings, tiling)

    def cell(self, bin_index: dict[Feature, np.ndarray], tiling: int = 0) -> np.ndarray:
        """phi_kt(o): tiling t's cell in the layer from the per-feature indices."""
        return _cell(tiling * self.cells_per_tiling, self.features(tiling), self.strides,
                     bin_index)


def _cell(first: int, features, strides, bin_index: dict[Feature, np.ndarray]) -> np.ndarray:
    """first + sum_i bin_i * stride_i, per run: a table's cell from its features' indices."""
    cell = np.full_like(bin_index[features[0]], first, dtype=np.int64)
    for feature, stride in zip(features, strides):
        cell = cell + bin_index[feature].astype(np.int64) * stride
    return cell


class Table(NamedTuple):
    """One table of the learner, a layer's tiling: what it reads, where it lies, how it learns."""

    features: tuple[Feature, ...]   # its features, in the layer's order of components
    strides: tuple[int, ...]        # each feature's row-major stride
    offset: int                     # its first cell in q
    weight: float                   # w_k, its layer's (eq. 12)
    step_size: float                # alpha_k / T_k (eq. 13 split over the layer's tilings)


def tables(layers: list[Layer]) -> list[Table]:
    """Every layer's tilings as tables, in the order of `q` (the module's layout)."""
    out, offset = [], 0
    for layer in layers:
        step = layer.step_size / layer.tilings
        for t in range(layer.tilings):
            out.append(Table(layer.features(t), layer.strides,
                             offset + t * layer.cells_per_tiling, layer.weight, step))
        offset += layer.n_cells
    return out


def features(layers: list[Layer]) -> list[Feature]:
    """The distinct features the tables read, in order of first appearance (for layers of one
    tiling: `components`' (name, bins) pairs)."""
    return list(dict.fromkeys(f for table in tables(layers) for f in table.features))


def components(layers: list[Layer]) -> dict[str, int]:
    """Every component any layer sees, with its bins, in order of first appearance (a
    component has one binning per learner: TDLearnerConfig checks it)."""
    out: dict[str, int] = {}
    for layer in layers:
        out.update(zip(layer.components, layer.bins))
    return out


def layout(layers: list[Layer]) -> list[dict]:
    """Where each layer lives in the one table: its inputs {component: bins}, weight, step
    size, first cell and number of cells (a saved agent's description of its `q`); a layer of
    offset tilings also its `tilings` T, its cells being T * prod(bins_i + 1), tiling t's from
    offset + t * prod(bins_i + 1) on (the module's layout)."""
    out, offset = [], 0
    for layer in layers:
        out.append({"inputs": dict(zip(layer.components, layer.bins)), "weight": layer.weight,
                    "step_size": layer.step_size, "offset": offset, "cells": layer.n_cells,
                    **({"tilings": layer.tilings} if layer.tilings > 1 else {})})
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
        Layer(tuple(spec.inputs), tuple(spec.inputs.values()), spec.weight, spec.step_size,
              spec.tilings)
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
        trace_decay: float = 0.0,
        traces: Literal["replacing", "accumulating"] = "replacing",
        trace_threshold: float = 1e-4,
    ):
        self.layers = layers
        self.bias = bias
        self.epsilon = epsilon
        self.gamma = gamma
        self.target = target
        self.n_actions = n_actions
        self.tables = tables(layers)
        self._features = features(layers)
        self.q = np.zeros((n_runs, sum(layer.n_cells for layer in layers), n_actions))
        self.updates = np.zeros(self.q.shape, dtype=np.int64)
        self._runs = np.arange(n_runs)
        self.trace_decay, self.traces, self.trace_threshold = trace_decay, traces, \
            trace_threshold
        self.e = np.zeros(self.q.shape) if trace_decay > 0 else None   # [run, cell, action]
        self._cell_steps = np.zeros(self.q.shape[1])    # alpha_k / T_k of each cell's table
        ends = [t.offset for t in self.tables[1:]] + [self.q.shape[1]]
        for table, end in zip(self.tables, ends):
            self._cell_steps[table.offset:end] = table.step_size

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
            trace_decay=cfg.trace_decay,
            traces=cfg.traces,
            trace_threshold=cfg.trace_threshold,
        )

    def restore(self, q: np.ndarray, updates: np.ndarray) -> None:
        """The tables [run, cell, action] set to saved ones (restore_tables)."""
        restore_tables(self, q, updates)

    def cells(self, bin_index: dict[Feature, np.ndarray]) -> list[np.ndarray]:
        """Absolute rows of `q`, one array [run] per table (a layer's tiling); every index is
        checked against its feature's tiles (a bin past the end would be another's cell)."""
        for feature in self._features:
            b = bin_index[feature]
            low, high = b.min(), b.max()
            n = feature_tiles(feature)
            if low < 0 or high >= n:
                bad = low if low < 0 else high
                raise IndexError(f"{feature[0]}: bin {bad} is outside 0 ... {n - 1}")
        return [_cell(t.offset, t.features, t.strides, bin_index) for t in self.tables]

    def q_values(self, cells: list[np.ndarray]) -> np.ndarray:
        """Q(o, .) = b + sum_k w_k sum_t Q_kt(phi_kt(o), .), shape [run, action] (eq. 12),
        table by table."""
        total = np.full((len(self._runs), self.n_actions), self.bias)
        for table, cell in zip(self.tables, cells):
            total = total + table.weight * self.q[self._runs, cell]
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

    def begin(self, runs) -> None:
        """A trial begins in the runs marked: their traces back to 0."""
        if self.e is not None:
            self.e[runs] = 0.0

    def update(self, cells: list[np.ndarray], actions: np.ndarray, delta: np.ndarray, active):
        """Q_kt(phi_kt(o), a) += (alpha_k / T_k) delta for every table, in the runs marked
        active (eq. 13); with traces, the visited cells marked and every traced value moved by
        (alpha_k / T_k) delta e_kt (the module's docstring)."""
        runs = self._runs[active]
        if self.e is None:
            for table, cell in zip(self.tables, cells):
                self.q[runs, cell[active], actions[active]] += table.step_size * delta[active]
                self.updates[runs, cell[active], actions[active]] += 1
            return
        for cell in cells:
            visited = (runs, cell[active], actions[active])
            self.e[visited] = self.e[visited] + 1.0 if self.traces == "accumulating" else 1.0
        e = self.e[runs]
        moved = e > 0
        step = self._cell_steps[None, :, None] * delta[active][:, None, None] * e
        self.q[runs] = np.where(moved, self.q[runs] + step, self.q[runs])
        self.updates[runs] += moved

    def fade(self, discount, active, greedy=True) -> None:
        """The traces of the active runs times gamma' lambda (0 where not `greedy`: Watkins's
        cut), those at or below the threshold cut to 0."""
        if self.e is None:
            return
        factor = np.broadcast_to(np.asarray(discount, dtype=float) * self.trace_decay,
                                 active.shape)
        keep = np.broadcast_to(greedy, active.shape)
        runs = self._runs[active]
        e = self.e[runs] * factor[active][:, None, None]
        e[e <= self.trace_threshold] = 0.0
        self.e[runs] = np.where(keep[active][:, None, None], e, 0.0)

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
            qv_after = self.q_values(cells_next)
            action_next = self.select(qv_after, *u_next)
            self.fade(discount, active,
                      qv_after[self._runs, action_next] == qv_after.max(axis=1))
            return action_next
        action_next = self.select(qv_next, *u_next)
        delta = self.td_error(reward, q_now, qv_next[self._runs, action_next], discount, terminal)
        self.update(cells, action, delta, active)
        self.fade(discount, active)
        return action_next
