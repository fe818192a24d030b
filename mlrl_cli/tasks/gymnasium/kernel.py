"""The runner's learning step compiled with numba: the twin of `MLRL.cells` / `learn` / `select`
over a batch of runs (mlrl_cli.core.learner), one loop over the runs around the compiled rule
(mlrl_cli.core.kernels), so both engines give the same bytes (tested).

The env is stepped and the observation binned outside (numpy, `Observation.bins`); these take
the bins of every feature [run, feature], the learner's tables and three named records, in the
manner of gymnax's EnvParams: core.kernels' `Tables` and rule (`Sarsa` or `QLearning`; built
once) and `Transition` (each run's step, new every call). The rule itself is core.kernels':
these loop over the runs and call it.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from mlrl_cli.core.kernels import (Step, Tables, begin, compiled_tables, learn, rule_of,
                                   table_cells, trace_arrays, trace_rule_of, traces_of)
from mlrl_cli.core.learner import MLRL


class Transition(NamedTuple):
    """Every run's step, arrays [run]: r, whether o' ends the episode, the pair of uniforms
    for a', and whether the run is still in its episodes (the others are left alone)."""

    reward: np.ndarray
    terminated: np.ndarray
    u_explore: np.ndarray
    u_choice: np.ndarray
    live: np.ndarray


def learner_constants(learner: MLRL, features: list):
    """The learner's tables over `features` (the distinct features binned, core/tiles.py) and
    its rule, as core.kernels reads them. The tables as arrays, not tuples: the kernels compile
    once for every shape of learner (twice: one rule type a target), and the env's step, not
    the rule, is what a step here costs."""
    tables = compiled_tables(learner.layers, features)
    return Tables(*(np.array(field) for field in tables)), rule_of(learner)


@njit(cache=True)
def learn_step(q, updates, bins, tables, rule, step, cells, action, trace_rule, traces):
    """Every live run's step: eq. 13 on every layer from (o, a, r, o'), then a' at o'
    (core.kernels.learn, with each run's traces of `traces`, TraceArrays, if `trace_rule` is
    a TraceRule); `cells` [run, table] and `action` [run] become o''s and a'. `bins`
    [run, feature] are o''s; `updates` counts each value's updates."""
    nxt = np.empty(cells.shape[1], dtype=np.int64)
    qv = np.empty(q.shape[2])
    for r in range(q.shape[0]):
        if not step.live[r]:
            continue
        table_cells(tables, bins[r], nxt)
        transition = Step(step.reward[r], rule.gamma, step.terminated[r], step.u_explore[r],
                          step.u_choice[r])
        action[r] = learn(q[r], updates[r], tables, rule, cells[r], action[r], transition, nxt,
                          qv, traces_of(trace_rule, traces, r))
        cells[r] = nxt


@njit(cache=True)
def first_actions(q, bins, tables, rule, u_explore, u_choice, mask, cells, action, trace_rule,
                  traces):
    """The masked runs' first action of an episode at o (`bins`): `cells` and `action`, their
    traces cleared (core.kernels.begin)."""
    qv = np.empty(q.shape[2])
    for r in range(q.shape[0]):
        if not mask[r]:
            continue
        table_cells(tables, bins[r], cells[r])
        action[r] = begin(q[r], tables, rule, cells[r], qv, u_explore[r], u_choice[r],
                          traces_of(trace_rule, traces, r))


def warm_up(learners) -> None:
    """Compile both kernels (or load them from numba's cache) for the runner's dtypes, for
    each rule and traces type (core.kernels' rule_of, trace_rule_of) that `learners` (TD
    learner configs) use: loading one costs about 0.15 s, so a kind nobody uses is not loaded."""
    q = np.zeros((1, 2, 2))
    bins = np.zeros((1, 1), np.int64)
    floats, flags = np.zeros(1), np.ones(1, bool)
    cells, action = np.zeros((1, 1), np.int64), np.zeros(1, np.int64)
    tables = Tables(np.zeros(1, np.int64), np.ones((1, 1), np.int64), np.ones(1), np.ones(1))
    kinds = {(type(rule_of(ln)), type(trace_rule_of(ln))): ln for ln in learners}
    for ln in kinds.values():
        rule, trace_rule = rule_of(ln), trace_rule_of(ln)
        traces = trace_arrays(trace_rule, 1, *q.shape[1:])
        first_actions(q, bins, tables, rule, floats, floats, flags, cells, action,
                      trace_rule, traces)
        learn_step(q, np.zeros(q.shape, np.int64), bins, tables, rule,
                   Transition(floats, ~flags, floats, floats, flags), cells, action,
                   trace_rule, traces)
