"""The one path of `mlrl train` and `mlrl sweep`: plan the units of a list of points, hold the
results folder (one run at a time) and claim it for the plan, let each task kind prepare what its units share, and run the units
not yet on disk."""
from __future__ import annotations

import gc
import math
import os
from pathlib import Path

from rich.console import Console

from mlrl_cli import tasks
from mlrl_cli.errors import ConfigError, ResultsError
from mlrl_cli.experiments.execute import Outcome, connect, execute, trials_on_disk
from mlrl_cli.experiments.runner import (Point, Unit, by_kind, of_learners, plan_hash,
                                         plan_units)
from mlrl_cli.experiments.sweep import checked_units
from mlrl_cli.results import (CONFIG, MANIFEST, claim, hold, learner_lengths, read_config,
                              read_manifest)


def run_plan(points: list[Point], out: Path, run: str, resolved_yaml: str, workers: int,
             scheduler: str | None, console: Console,
             extra_files: dict[str, str] | None = None,
             learners: list[str] | None = None, checkpoint: float = 0.0) -> Outcome:
    """`run` (train or sweep) of `points` into `out`, with config.yaml `resolved_yaml` and any
    `extra_files`; on `workers` local processes, or on the Dask cluster at `scheduler`.
    `learners` (a train only): run only these learners to the config's trials, the others left
    as they are on disk (the manifest records each learner's length). `checkpoint`: execute's."""
    if workers < 1:
        raise ConfigError(f"--workers: must be >= 1, got {workers}")
    if not (math.isfinite(checkpoint) and checkpoint >= 0):
        raise ConfigError(f"--checkpoint: seconds >= 0, got {checkpoint}")
    units = plan_units(points)
    names = list(dict.fromkeys(u.learner for u in units))
    todo = of_learners(units, learners, "the config")
    check_memory(todo, workers if scheduler is None else 1)   # before anything is written
    client = connect(scheduler) if scheduler else None
    try:
        say = lambda line: console.print(line, markup=False, soft_wrap=True)   # noqa: E731
        with hold(out, note=say):
            # one run at a time: a second one is refused before it writes anything
            done = trials_on_disk(todo, out, say)   # fewer trials than on disk: refused, unwritten
            lengths = None
            if run == "train" and points:
                lengths = {**{n: points[0].config.trials for n in names},
                           **lengths_on_disk(out, names, learners)}
                lengths.update({n: points[0].config.trials for n in learners or names})
            grown = grown_from(out, units, run)
            claim(out, plan_hash(units), run, units[0].point.config.name if units else "",
                  len(units), resolved_yaml, extra_files, lengths, grown and grown[0])
            if grown:
                say(f"{out}: learner(s) {', '.join(grown[1])} added to the run it holds (its "
                    "other learners' results are kept as they are)")
            # what start-up built (imports, config, plan) lives as long as the process: frozen,
            # the collections of forked workers never walk it nor copy its pages
            gc.freeze()
            for kind, of_kind in by_kind(points).items():
                tasks.get(kind).prepare(of_kind, out, console)
            return execute(todo, out, workers=workers, client=client, console=console, done=done,
                           checkpoint=checkpoint)
    finally:
        if client is not None:
            client.close()


def grown_from(out: Path, units: list[Unit], run: str) -> tuple[str, list[str]] | None:
    """(the plan a folder of a `run` (train or sweep) records, the learners added) if `units`
    are that plan's units and those of new learners alone: a config that adds learners to the
    run the folder holds (each of its learners, task, seeds and sweep points as they were).
    None for anything else: the same plan, another one, a folder of the other kind of run, or
    one whose config.yaml does not match its manifest."""
    if not (out / MANIFEST).is_file():
        return None
    try:
        recorded = read_manifest(out)
        if recorded.get("kind") != run or recorded.get("plan") == plan_hash(units):
            return None           # another kind of run, or this run itself (a rerun)
        old = checked_units(out)
    except (ConfigError, ResultsError):
        return None
    old_names, old_learners = {u.name for u in old}, {u.learner for u in old}
    new_names = {u.name for u in units}
    added = list(dict.fromkeys(u.learner for u in units if u.learner not in old_learners))
    if not added or not old_names <= new_names:
        return None
    if any(u.learner not in added for u in units if u.name not in old_names):
        return None               # an old learner's units changed (its seeds): another run
    return plan_hash(old), added


def lengths_on_disk(out: Path, names: list[str], learners: list[str] | None) -> dict[str, int]:
    """The recorded length of each learner a run leaves as it is (all but `learners`): the
    manifest's, or for a folder that records none, the trials of its config.yaml."""
    if not learners:
        return {}
    recorded = learner_lengths(out)
    if not recorded and (out / CONFIG).is_file():
        trials = read_config(out).get("trials")
        if type(trials) is int:
            recorded = {n: trials for n in names}
    return {n: recorded[n] for n in names if n in recorded and n not in learners}


BYTES_PER_TRIAL = 1 + 8 + 8
"""What a run keeps of each trial at least, until its unit's part is written [bytes]: success
(bool), steps (int64), return (float64)."""
BYTES_PER_CELL = 8 + 8
"""What a learner keeps of each cell and action [bytes]: Q (float64) and its update count
(int64)."""
BYTES_PER_TRACE = 3 * 8 + 8 + 8
"""What eligibility traces (trace_decay > 0) add for each cell and action [bytes]: its entry in
the list of traced cells (cell, action, table: int64), its trace (float64) and its slot
(int64), core.kernels.trace_arrays."""


def unit_memory(unit: Unit) -> int:
    """A lower bound of the memory a unit needs [bytes]: its learner's tables and, with
    eligibility traces, their lists (one action per cell counted: a kind has at least one) and
    its outcome arrays, for each of its seeds."""
    cfg = unit.point.config
    learner = cfg.learners[unit.learner]
    cells = 0
    for layer in getattr(learner, "layers", []):
        tiles = [n + (layer.tilings > 1) for n in layer.inputs.values()]
        cells += layer.tilings * math.prod(tiles)
    per_cell = BYTES_PER_CELL + (BYTES_PER_TRACE if getattr(learner, "trace_decay", 0) else 0)
    return len(unit.seeds) * (cells * per_cell + cfg.trials * BYTES_PER_TRIAL)


def machine_memory() -> int | None:
    """The machine's physical memory [bytes], None where the OS does not say."""
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return None


def check_memory(units: list[Unit], workers: int) -> None:
    """Refuse in one line a plan whose units cannot fit in this machine's memory, `workers` of
    them at a time (the largest), with the figure: better now than a MemoryError in every unit
    after the folder was claimed."""
    have = machine_memory()
    if have is None or not units:
        return
    need = sorted((unit_memory(u), i) for i, u in enumerate(units))[::-1]
    largest = units[need[0][1]]
    peak = sum(n for n, _ in need[:max(1, workers)])
    if peak > have:
        cfg = largest.point.config
        raise ConfigError(
            f"{largest.describe()}: needs at least {_size(peak)} of memory ({_size(need[0][0])} "
            f"a unit of {len(largest.seeds)} seeds x {cfg.trials:,} trials and its tables, "
            f"{min(workers, len(units))} at a time); this machine has {_size(have)}: use fewer "
            "bins, trials or seeds_per_unit")


def _size(n: int) -> str:
    for unit, scale in (("TiB", 1 << 40), ("GiB", 1 << 30), ("MiB", 1 << 20)):
        if n >= scale:
            return f"{n / scale:,.1f} {unit}"
    return f"{n / 1024:,.1f} kiB"
