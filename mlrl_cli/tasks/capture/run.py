"""The capture experiment (paper, 3.1): one learner over a set of seeds, trial by trial.

`run_units` is the capture task's runner of the units that share a block of seeds (one per
learner): `run_captures` runs them on tasks/unit.py's skeleton (`run_loops`), each learner a
`UnitLoop` (`_LearnerRun`) that steps through the blocks of every run's random numbers
(`streams`, drawn once for every learner, `_Blocks`) with the compiled loop (`kernel`, engine
"numba") or the numpy reference (`run_block_numpy`, engine "numpy"), and takes dominance
snapshots after the configured trials; `run_units` here turns the results into their tables.
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from mlrl_cli.core.dominance import dominance, updated
from mlrl_cli.core.kernels import compiled_tables, rule_of, trace_arrays, trace_rule_of
from mlrl_cli.core.learner import MLRL, features as learner_features, layout
from mlrl_cli.core.tiles import offset, tiles
from mlrl_cli.core.spec import TDLearnerConfig
from mlrl_cli.results import Columns, SavedAgent
from mlrl_cli.tasks.capture import env, optimal
from mlrl_cli.tasks.capture.binning import Binning
from mlrl_cli.tasks.capture.config import (COMPONENTS, DOMINANCE, UPDATED, CaptureTask,
                                           OptimalReferenceConfig)
from mlrl_cli.tasks.capture.kernel import (TDLayout, run_reference_block, run_td_block,
                                           task_params)
from mlrl_cli.tasks.capture.streams import Draws, draw_block, run_generators
from mlrl_cli.tasks.unit import UnitLoop, UnitResult, UnitRun, outcome_arrays, run_loops

BLOCK_TRIALS = 1000
"""Trials drawn and stepped at once; results do not depend on it (streams are per kind)."""


def run_block_numpy(task: CaptureTask, learner: MLRL | None, reference: str | None,
                    draws: Draws, optimum: optimal.Solution | None = None):
    """The numpy reference: all runs step together, one Python iteration per step. A
    reference is References 1 or 2 by target, or an optimal policy (`optimum`)."""
    actor = optimal.Actor(task, optimum) if optimum is not None else None
    n_runs, n_trials = draws.sign_u.shape
    success, steps, returns = outcome_arrays((n_runs, n_trials))
    features = learner_features(learner.layers) if learner else []
    binning = Binning(task)

    def bins(state):
        return {f: binning.index(f[0], getattr(state, f[0]), f[1], offset(f)) for f in features}

    for k in range(n_trials):
        state = env.reset(task, draws.sign_u[:, k], draws.noise[:, k, 0])
        active = np.ones(n_runs, dtype=bool)
        total = np.zeros(n_runs)
        if actor:
            actor.reset(state)
        if learner:
            cells = learner.cells(bins(state))
            learner.begin(active)
            action = learner.select(learner.q_values(cells), *draws.policy[:, k, 0].T)
        for t in range(task.steps_per_trial):
            if actor:
                action = actor.act(t, state)
            elif reference:
                action = env.reference_action(task, state, reference)
            state, reward, done = env.step(task, state, action, draws.noise[:, k, t + 1])
            if actor:
                actor.observe(state)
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


def _block_edges(first: int, n_trials: int, snapshots: list[int]) -> list[int]:
    """Where blocks of trials end, from trial `first` (a continued run's) to n_trials."""
    edges = set(range(first, n_trials, BLOCK_TRIALS)) | {first, n_trials} | \
        {s for s in snapshots if first < s <= n_trials}
    return sorted(edges)


def run_capture(
    task: CaptureTask,
    learner_cfg,
    seeds: list[int],
    n_trials: int,
    snapshots: list[int],
    engine: str = "numba",
    on_trials: Callable[[int], None] | None = None,
) -> UnitResult:
    """Run one learner (or reference) on the given seeds for n_trials trials each."""
    return run_captures(task, {"": learner_cfg}, seeds, n_trials, snapshots, engine,
                        on_trials)[""]


def run_captures(
    task: CaptureTask,
    learner_cfgs: dict,
    seeds: list[int],
    n_trials: int,
    snapshots: list[int],
    engine: str = "numba",
    on_trials: Callable[[int], None] | None = None,
    start: dict[str, SavedAgent] | None = None,
) -> dict[str, UnitResult]:
    """Run several learners (or references), {name: config}, on the same seeds: each block of
    trials is drawn once and every learner steps through it, as it would through its own copy
    of the seeds' streams (the draws do not depend on the learner).

    `start`, {name: saved agent} for every learner, continues them from their saved trials
    (all the same) and streams: the results then hold the trials from there to n_trials. A
    learner's `own` holds its D_1 snapshots {trial: [run, *first layer bins]} ("dominance"),
    which of those cells were ever updated ("updated"), its first layer's components
    ("first_layer") and the learner (MLRL, "learner")."""
    generators = [run_generators(s) for s in seeds]
    units = {name: UnitRun(seeds, n_trials, start[name] if start else None, on_trials)
             for name in learner_cfgs}
    first = next(iter(units.values())).first
    if start:
        saved = next(iter(start.values()))
        for streams, state in zip(generators, saved.streams):   # none: tables only
            for name, generator in streams.items():
                generator.bit_generator.state = state[name]
    blocks = _Blocks(generators, task.steps_per_trial, _block_edges(first, n_trials, snapshots))
    return run_loops({name: _LearnerRun(task, cfg, units[name], engine, blocks, snapshots)
                      for name, cfg in learner_cfgs.items()})


class _Blocks:
    """The draws of a run_captures' blocks of trials, each drawn once from the seeds' streams
    for every learner (they step through a block in turn, run_loops' order) and kept until
    the next is asked for."""

    def __init__(self, generators: list[dict], steps: int, edges: list[int]):
        self.generators, self.steps, self.edges = generators, steps, edges
        self.at, self.draws = None, None

    def block(self, begin: int, stop: int) -> Draws:
        if self.at != begin:
            self.at, self.draws = begin, draw_block(self.generators, stop - begin, self.steps)
        return self.draws

    def streams(self) -> list[dict]:
        """Each run's streams where they are now."""
        return [{name: g.bit_generator.state for name, g in run_streams.items()}
                for run_streams in self.generators]


class _LearnerRun(UnitLoop):
    """One learner of a run_captures: its blocks of trials (the shared `blocks`) through the
    compiled loop or the numpy reference, its D_1 snapshots after the `snapshots` trials."""

    def __init__(self, task: CaptureTask, cfg, unit: UnitRun, engine: str, blocks: _Blocks,
                 snapshots: list[int]):
        self.task, self.engine, self.unit = task, engine, unit
        self.blocks, self.snapshots = blocks, snapshots
        self.is_td = isinstance(cfg, TDLearnerConfig)
        self.learner = (MLRL.from_config(cfg, len(unit.seeds), env.N_ACTIONS) if self.is_td
                        else None)
        if self.is_td:
            unit.restore(self.learner)
        self.reference = None if self.is_td else cfg.target
        self.optimum = (optimal.solved(task, cfg) if isinstance(cfg, OptimalReferenceConfig)
                        else None)
        self.layout = td_layout(self.learner) if self.is_td and engine == "numba" else None
        self.snaps: dict[int, np.ndarray] = {}
        self.updated: dict[int, np.ndarray] = {}

    def pieces(self):
        edges, first = self.blocks.edges, self.unit.first
        for begin, stop in zip(edges[:-1], edges[1:]):
            self.step_block(self.blocks.block(begin, stop), begin - first, stop - first, stop)
            yield (stop - begin) * len(self.unit.seeds)

    def step_block(self, draws: Draws, start: int, stop: int, done: int) -> None:
        """Trials start ... stop - 1 of this run's arrays; `done`: the trials completed after
        them (the run's own count, which names the snapshots)."""
        task, learner = self.task, self.learner
        if self.engine == "numpy":
            block = run_block_numpy(task, learner, self.reference, draws, self.optimum)
        elif self.optimum is not None:
            block = outcome_arrays(draws.sign_u.shape)
            optimal.run_optimal(task, self.optimum, draws, block)
        elif self.is_td:
            block = _run_td_numba(task, learner, self.layout, draws)
        else:
            block = _run_reference_numba(task, self.reference, draws)
        for dst, src in zip(self.unit.outcomes, block):
            dst[:, start:stop] = src
        if self.is_td and len(learner.layers) > 1 and done in self.snapshots and untiled(learner):
            self.snaps[done] = dominance(learner.q, learner.layers, learner.bias)
            self.updated[done] = updated(learner.q, learner.layers)

    def result(self) -> UnitResult:
        lr = self.learner
        meta = {"n_actions": env.N_ACTIONS, **({"layers": layout(lr.layers)} if lr else {})}
        return self.unit.result(self.blocks.streams(), lr.q if lr else None,
                                lr.updates if lr else None, meta,
                                own={"dominance": self.snaps, "updated": self.updated,
                                     "first_layer": lr.layers[0].components if lr else (),
                                     "learner": lr})


def untiled(learner: MLRL) -> bool:
    """Whether every layer has one tiling: D_1 (eq. 15) is defined over the bins of such
    layers (a cell of the full grid is an observation's cell in every layer); a learner with
    offset tilings gets no dominance snapshots (docs/gymnasium.md, "Tile-coded layers")."""
    return all(layer.tilings == 1 for layer in learner.layers)


def td_layout(learner: MLRL) -> TDLayout:
    """What run_td_block takes of the learner: its features and tables (its layers' tilings)
    as tuples (its type, so one compilation per number of tables and of features) and its
    constants."""
    features = learner_features(learner.layers)
    codes = {name: i for i, name in enumerate(COMPONENTS)}
    return TDLayout(tuple(codes[f[0]] for f in features), tuple(f[1] for f in features),
                    tuple(float(offset(f) or 0.0) for f in features),
                    tuple(tiles(f) for f in features),
                    compiled_tables(learner.layers, features), rule_of(learner),
                    trace_rule_of(learner))


def _run_td_numba(task: CaptureTask, learner: MLRL, layout: TDLayout, draws: Draws):
    out = outcome_arrays(draws.sign_u.shape)
    run_td_block(learner.q, learner.updates, task_params(task), layout, draws, out,
                 trace_arrays(layout.trace, *learner.q.shape))
    return out


def _run_reference_numba(task, reference: str, draws: Draws):
    out = outcome_arrays(draws.sign_u.shape)
    run_reference_block(task_params(task), reference == "position_plus_mean_step", draws, out)
    return out


def dominance_table(learner: str, result: UnitResult) -> Columns | None:
    """D_1 snapshots, one row per (seed, snapshot trial, first-layer cell)."""
    snapshots, updates = result.own["dominance"], result.own["updated"]
    if not snapshots:
        return None
    trials = sorted(snapshots)
    d1 = np.stack([snapshots[t] for t in trials])  # [snapshot, run, *first layer bins]
    n_snaps, n_runs = d1.shape[:2]
    n_cells = int(np.prod(d1.shape[2:]))
    idx = np.indices(d1.shape[2:]).reshape(d1.ndim - 2, -1)
    columns: Columns = {
        "learner": learner,
        "seed": np.tile(np.repeat(np.asarray(result.seeds, dtype=np.int64), n_cells), n_snaps),
        "trial": np.repeat(np.asarray(trials, dtype=np.int64), n_runs * n_cells)}
    for name, col in zip(result.own["first_layer"], idx):
        columns[f"i_{name}"] = np.tile(col.astype(np.int64), n_snaps * n_runs)
    columns["d1"] = d1.reshape(-1).astype(np.float64)
    if updates:
        columns[UPDATED] = np.stack([updates[t] for t in trials]).reshape(-1)
    return columns


def run_units(config, learners: list[str], seeds: list[int], on_trials=None,
              start: dict[str, SavedAgent] | None = None) -> dict[str, dict]:
    """Units of an experiment config that share their seeds, one per learner, run on the
    same draws (continued from `start`, their saved agents, if given): {learner: {dataset:
    columns, AGENT: saved agent}}, their trials, for learners of two or more layers their
    dominance snapshots, and the agent each leaves."""
    results = run_captures(config.task, {name: config.learners[name] for name in learners},
                           list(seeds), config.trials, config.dominance_snapshots,
                           config.engine, on_trials, start)
    out = {}
    for learner, result in results.items():
        dom = dominance_table(learner, result)
        if dom is not None:
            result.datasets[DOMINANCE] = dom
        out[learner] = result.tables(learner)
    return out
