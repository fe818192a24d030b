"""A unit of work as every task kind runs it: one learner (or reference) on a block of seeds.

What is the same for every kind lives here, and a kind's runner (`tasks/<kind>/run.py`) supplies
only its own: its env step, its binning and the record of a trial.

    run_loops    the one skeleton that runs units, of every kind: each unit's UnitLoop runs its
                 trials piece by piece (units that share their draws, the capture task's
                 learners on one block of seeds, step through each piece together), the
                 progress is reported after each piece, and each unit ends with its UnitResult.
    UnitLoop     what a kind supplies: built on its UnitRun, a generator of the pieces of its
                 trials (its env step, binning and learner, recording each trial on the unit)
                 and the result it leaves.
    UnitRun      the bookkeeping of a unit, from its seeds and, when continued, its saved agent:
                 where it starts (the trials it holds), whether its streams go on from the
                 agent's, each run's streams from its seed (core.generators.run_streams), the
                 outcomes [run, trial] and a kind's own per-trial columns, the progress
                 reported, and what it ends with:
    UnitResult   the one result of a unit: its outcomes, the agent it leaves (results.SavedAgent)
                 and a kind's own datasets (the capture task's D_1 snapshots); `tables(learner)`
                 is what TaskKind.run_unit(s) hands the experiment runner.
    Outcomes     the outcomes [run, trial] a compiled loop fills (a named tuple: numba takes it).
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, Callable, Iterator, NamedTuple

import numpy as np

from mlrl_cli.core.generators import generator_from, run_streams
from mlrl_cli.results import AGENT, TRIALS, Columns, SavedAgent, trial_columns


class Outcomes(NamedTuple):
    """Per trial [run, trial]: whether it succeeded, its steps and its return."""

    success: np.ndarray      # bool
    steps: np.ndarray        # int64
    returns: np.ndarray      # float64


def outcome_arrays(shape) -> Outcomes:
    """Fresh outcomes [run, trial]."""
    return Outcomes(np.zeros(shape, dtype=bool), np.zeros(shape, dtype=np.int64), np.zeros(shape))


@dataclass
class UnitResult:
    """A unit's outcomes [run, trial] of trials first, first + 1, ..., the agent it leaves and
    what the kind adds: per-trial columns {name: [run, trial]} and datasets {name: columns}."""

    seeds: list[int]
    outcomes: Outcomes
    agent: SavedAgent
    first: int = 0
    columns: dict[str, np.ndarray] = field(default_factory=dict)
    datasets: dict[str, Columns] = field(default_factory=dict)
    own: dict[str, Any] = field(default_factory=dict)
    """What the kind keeps of the run beyond its tables, for its own readers and tests (the
    capture task: the D_1 snapshots; the gymnasium task: the env steps taken)."""

    @property
    def q(self) -> np.ndarray | None:
        """The learner's final tables [run, cell, action] (None: a reference)."""
        return self.agent.q

    @property
    def success(self) -> np.ndarray:
        return self.outcomes.success

    @property
    def steps(self) -> np.ndarray:
        return self.outcomes.steps

    @property
    def returns(self) -> np.ndarray:
        return self.outcomes.returns

    def tables(self, learner: str) -> dict:
        """{dataset: columns, AGENT: saved agent}: the trials (one row per seed and trial, the
        kind's columns after the common ones), the kind's datasets, the agent named."""
        trials = trial_columns(learner, self.seeds, *self.outcomes, self.first)
        trials.update({name: values.reshape(-1) for name, values in self.columns.items()})
        self.agent.learner = learner
        return {TRIALS: trials, **self.datasets, AGENT: self.agent}


class UnitRun:
    """The bookkeeping of one unit: see the module. `n_trials` is the trials each seed ends
    with; `start`, the unit's saved agent of fewer trials, continues it (its tables are the
    kind's to restore, with `restore`); `columns`, the kind's own per-trial columns (float)."""

    def __init__(self, seeds: list[int], n_trials: int, start: SavedAgent | None = None,
                 on_trials: Callable[[int], None] | None = None, columns: tuple[str, ...] = ()):
        self.seeds = list(seeds)
        self.start = start
        self.first = start.trials if start else 0
        self.resumes = bool(start and start.streams)   # a saved agent's tables alone: fresh
        shape = (len(self.seeds), n_trials - self.first)
        self.n_trials = n_trials
        self.outcomes = outcome_arrays(shape)
        self.columns = {name: np.zeros(shape) for name in columns}
        self.on_trials = on_trials

    @property
    def trials(self) -> int:
        """The trials each seed runs in this call (after those of the saved agent)."""
        return self.n_trials - self.first

    def fresh_streams(self) -> list[tuple[int, np.random.Generator]]:
        """Each seed's (env seed, learner's generator), core.generators.run_streams."""
        return [run_streams(seed) for seed in self.seeds]

    def saved_stream(self, run: int, name: str) -> np.random.Generator:
        """The generator of stream `name` of run `run` where the saved agent left it."""
        return generator_from(self.start.streams[run][name])

    def restore(self, learner, run: int | None = None) -> None:
        """The learner's tables set to the saved agent's (run `run`'s row for a one-run
        learner; all rows for a batch), if the unit continues one."""
        if self.start:
            if run is None:
                learner.restore(self.start.q, self.start.updates)
            else:
                learner.restore(self.start.q[run], self.start.updates[run])

    def record(self, run, trial, success, steps, total, **columns) -> None:
        """Trial `trial` (counted from this call's first) of run `run` ended (arrays of runs
        and trials, or one of each)."""
        out = self.outcomes
        out.success[run, trial], out.steps[run, trial], out.returns[run, trial] = \
            success, steps, total
        for name, value in columns.items():
            self.columns[name][run, trial] = value

    def progress(self, trials: int) -> None:
        """`trials` more trials done, for the caller's progress bar."""
        if self.on_trials and trials:
            self.on_trials(trials)

    def result(self, streams: list[dict] | None, q, updates, meta: dict,
               datasets: dict[str, Columns] | None = None,
               own: dict[str, Any] | None = None) -> UnitResult:
        """The unit's result: its outcomes and the agent it leaves, with each run's `streams`
        where they stopped, the tables [run, cell, action] (None: a reference) and `meta`;
        the kind's `datasets` and `own` (UnitResult's)."""
        agent = SavedAgent("", self.seeds, self.n_trials, streams, q, updates, meta)
        return UnitResult(self.seeds, self.outcomes, agent, self.first, self.columns,
                          datasets or {}, own or {})


class UnitLoop(ABC):
    """A kind's own part of running one unit (`run_loops` is the rest). Built on the unit's
    `UnitRun` (its streams from the seeds or the saved agent, its learner's tables restored),
    `pieces` runs the unit's trials in pieces, recording each ended trial on the unit
    (`UnitRun.record`) and yielding how many trials, over all its runs, each piece ended;
    `result` is what the unit leaves once they are run (`UnitRun.result`)."""

    unit: UnitRun

    @abstractmethod
    def pieces(self) -> Iterator[int]:
        """The unit's trials, piece by piece: each yields the trials it ended."""

    @abstractmethod
    def result(self) -> UnitResult:
        """What the unit leaves, once its pieces are run."""


def run_loops(loops: dict[str, UnitLoop]) -> dict[str, UnitResult]:
    """Run units, {name: its UnitLoop}: every unit's next piece in turn until all are done (the
    units that share a block of draws step through it together), each piece's trials
    reported to the unit's progress; then every unit's result."""
    going = {name: loop.pieces() for name, loop in loops.items()}
    try:
        while going:
            for name, pieces in list(going.items()):
                trials = next(pieces, None)
                if trials is None:
                    del going[name]
                else:
                    loops[name].unit.progress(trials)
    finally:      # an error or an interrupt: every unit's envs closed now, not when collected
        for pieces in going.values():
            pieces.close()
    return {name: loop.result() for name, loop in loops.items()}
