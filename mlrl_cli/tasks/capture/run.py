"""The capture experiment (paper, 3.1): one learner over a set of seeds, trial by trial.

`run_unit` is the capture task's runner of a unit of work: `run_capture` draws each run's
random numbers block by block (`streams`), steps them with the compiled loop (`kernel`, engine
"numba") or the numpy reference (`run_block_numpy`, engine "numpy"), and takes dominance
snapshots after the configured trials; `run_unit` turns the result into its tables.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
import pandas as pd

from mlrl_cli.core.dominance import dominance
from mlrl_cli.core.kernels import layer_tables
from mlrl_cli.core.learner import MLRL, components
from mlrl_cli.core.spec import TDLearnerConfig
from mlrl_cli.results import DOMINANCE, TRIALS, trials_table
from mlrl_cli.tasks.capture import env
from mlrl_cli.tasks.capture.binning import Binning
from mlrl_cli.tasks.capture.config import COMPONENTS, CaptureTask
from mlrl_cli.tasks.capture.kernel import run_reference_block, run_td_block
from mlrl_cli.tasks.capture.streams import Draws, draw_block, run_generators

BLOCK_TRIALS = 1000
"""Trials drawn and stepped at once; results do not depend on it (streams are per kind)."""


@dataclass
class CaptureResult:
    """Per-trial outcomes [run, trial] and dominance snapshots {trial: [run, *first layer bins]}."""

    seeds: list[int]
    success: np.ndarray
    steps: np.ndarray
    returns: np.ndarray
    dominance: dict[int, np.ndarray]
    first_layer: tuple[str, ...] = ()
    q: np.ndarray | None = None  # the learner's final tables [run, cell, action]


def _task_vector(task: CaptureTask) -> np.ndarray:
    return np.array([task.sight_radius, task.steps_per_trial, task.capture_radius, task.robot_step,
                     task.agent_mean_step, task.agent_std, task.ydot_max], dtype=np.float64)


def run_block_numpy(task: CaptureTask, learner: MLRL | None, reference: str | None,
                    draws: Draws):
    """The numpy reference: all runs step together, one Python iteration per step."""
    n_runs, n_trials = draws.sign_u.shape
    success, steps, returns = _outcome_arrays((n_runs, n_trials))
    features = list(components(learner.layers).items()) if learner else []
    binning = Binning(task)

    def bins(state):
        return {(c, n): binning.index(c, getattr(state, c), n) for c, n in features}

    for k in range(n_trials):
        state = env.reset(task, draws.sign_u[:, k], draws.noise[:, k, 0])
        active = np.ones(n_runs, dtype=bool)
        total = np.zeros(n_runs)
        if learner:
            cells = learner.cells(bins(state))
            action = learner.select(learner.q_values(cells), *draws.policy[:, k, 0].T)
        for t in range(task.steps_per_trial):
            if reference:
                action = env.reference_action(task, state, reference)
            state, reward, done = env.step(task, state, action, draws.noise[:, k, t + 1])
            reward = np.where(active, reward, 0.0)
            total = total + reward
            ending = active & done
            success[ending, k] = reward[ending] == 1.0
            steps[ending, k] = t + 1
            returns[ending, k] = total[ending]
            if learner:
                cells_next = learner.cells(bins(state))
                u = draws.policy[:, k, min(t + 1, task.steps_per_trial - 1)].T
                action = learner.learn(cells, action, reward, cells_next, learner.gamma, done, u,
                                       active)
                cells = cells_next
            active = active & ~done
            if not active.any():
                break
    return success, steps, returns


def _block_edges(n_trials: int, snapshots: list[int]) -> list[int]:
    edges = set(range(0, n_trials, BLOCK_TRIALS)) | {n_trials} | {s for s in snapshots if s <= n_trials}
    return sorted(edges)


def run_capture(
    task: CaptureTask,
    learner_cfg,
    seeds: list[int],
    n_trials: int,
    snapshots: list[int],
    engine: str = "numba",
    on_trials: Callable[[int], None] | None = None,
) -> CaptureResult:
    """Run one learner (or reference) on the given seeds for n_trials trials each."""
    n_runs = len(seeds)
    generators = [run_generators(s) for s in seeds]
    success, steps, returns = _outcome_arrays((n_runs, n_trials))
    is_td = isinstance(learner_cfg, TDLearnerConfig)
    learner = MLRL.from_config(learner_cfg, n_runs, env.N_ACTIONS) if is_td else None
    reference = None if is_td else learner_cfg.target
    snaps: dict[int, np.ndarray] = {}
    if engine == "numba":
        compiled = _compiled_arguments(task, learner) if is_td else None
    edges = _block_edges(n_trials, snapshots)
    for start, stop in zip(edges[:-1], edges[1:]):
        draws = draw_block(generators, stop - start, task.steps_per_trial)
        if engine == "numpy":
            block = run_block_numpy(task, learner, reference, draws)
        elif is_td:
            block = _run_td_numba(learner, compiled, draws)
        else:
            block = _run_reference_numba(task, reference, draws)
        for dst, src in zip((success, steps, returns), block):
            dst[:, start:stop] = src
        if is_td and len(learner.layers) > 1 and stop in snapshots:
            snaps[stop] = dominance(learner.q, learner.layers, learner.bias)
        if on_trials:
            on_trials((stop - start) * n_runs)
    first = learner.layers[0].components if is_td else ()
    return CaptureResult(list(seeds), success, steps, returns, snaps, first,
                         learner.q if is_td else None)


def _compiled_arguments(task, learner: MLRL):
    features = list(components(learner.layers).items())
    codes = {name: i for i, name in enumerate(COMPONENTS)}
    feat_comp = np.array([codes[c] for c, _ in features], dtype=np.int64)
    feat_bins = np.array([n for _, n in features], dtype=np.int64)
    layer_feature, layer_stride, layer_ncomp, offsets = layer_tables(learner.layers, features)
    weights = np.array([layer.weight for layer in learner.layers])
    step_sizes = np.array([layer.step_size for layer in learner.layers])
    return (_task_vector(task), feat_comp, feat_bins, layer_feature, layer_stride, layer_ncomp,
            offsets, weights, step_sizes)


def _outcome_arrays(shape):
    """Fresh (success, steps, returns) for a block [run, trial], as the run_block_* fill them."""
    return np.zeros(shape, dtype=bool), np.zeros(shape, dtype=np.int64), np.zeros(shape)


def _run_td_numba(learner: MLRL, compiled, draws: Draws):
    out = _outcome_arrays(draws.sign_u.shape)
    run_td_block(learner.q, *compiled, learner.bias, learner.epsilon, learner.gamma,
                 learner.target == "q_learning", draws.sign_u, draws.noise, draws.policy, *out)
    return out


def _run_reference_numba(task, reference: str, draws: Draws):
    out = _outcome_arrays(draws.sign_u.shape)
    run_reference_block(_task_vector(task), reference == "position_plus_mean_step",
                        draws.sign_u, draws.noise, *out)
    return out


def dominance_table(learner: str, result: CaptureResult) -> pd.DataFrame | None:
    """D_1 snapshots, one row per (seed, snapshot trial, first-layer cell)."""
    if not result.dominance:
        return None
    rows = []
    for trial, d1 in sorted(result.dominance.items()):
        shape = d1.shape[1:]
        idx = np.indices(shape).reshape(len(shape), -1)
        for r, seed in enumerate(result.seeds):
            frame = {"learner": learner, "seed": np.int64(seed), "trial": np.int64(trial)}
            for name, col in zip(result.first_layer, idx):
                frame[f"i_{name}"] = col.astype(np.int64)
            frame["d1"] = d1[r].reshape(-1).astype(np.float64)
            rows.append(pd.DataFrame(frame))
    return pd.concat(rows, ignore_index=True)


def run_unit(config, learner: str, seeds: list[int], on_trials=None) -> dict[str, pd.DataFrame]:
    """One unit of an experiment config: its trials and, for learners of two or more layers,
    their dominance snapshots."""
    result = run_capture(config.task, config.learners[learner], list(seeds), config.trials,
                         config.dominance_snapshots, config.engine, on_trials)
    tables = {TRIALS: trials_table(learner, result.seeds, result.success, result.steps,
                                   result.returns)}
    dom = dominance_table(learner, result)
    if dom is not None:
        tables[DOMINANCE] = dom
    return tables
