"""Run a plan's units on local processes or a Dask cluster, with progress and resumption."""
from __future__ import annotations

import concurrent.futures as cf
import contextlib
import logging
import threading
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from rich.console import Console
from rich.markup import escape
from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn,
                           TimeElapsedColumn, TimeRemainingColumn)

from mlrl_cli.errors import ConfigError, ResultsError
from mlrl_cli import tasks
from mlrl_cli.experiments.pool import WorkerKilled, WorkerPool
from mlrl_cli.experiments.runner import (Job, Unit, by_kind, compute_steps, plan_jobs,
                                         read_window_rates, run_job, write_last)
from mlrl_cli.results import (ForeignAgent, check_unit_files, remove_stale_temporaries,
                              unit_trials)


@dataclass
class Outcome:
    total: int
    skipped: int = 0
    done: int = 0
    failed: list[tuple[Unit, str]] = field(default_factory=list)
    interrupted: bool = False
    continued: int = 0       # units continued from their saved agents
    rates: list = field(default_factory=list)   # per-seed window rates of the units (columns):
    # those run, as they return them; those skipped, read back from their parts
    scheduler_lost: str | None = None   # the Dask scheduler's address, if it went away


@dataclass(frozen=True)
class Steps:
    """How a kind of job is done: `compute(job, out, on_trials)` in a worker, `write(job, out,
    computed)` (per unit: (result, error)), and `run`, both in one call of a worker's (a
    top-level function: workers and Dask pickle it by name)."""

    compute: Callable
    write: Callable
    run: Callable


TRAINING = Steps(compute_steps, write_last, run_job)
"""A plan's jobs: their units trained and their parts and agents written."""


def warm_up(units: list[Unit]) -> None:
    """Each task kind compiles (or loads from cache) its kernels once, before workers fork."""
    for kind, of_kind in by_kind(units).items():
        tasks.get(kind).warm_up([u.point.config for u in of_kind])


def _last_line(exc: BaseException) -> str:
    if isinstance(exc, WorkerKilled):    # says all there is: "worker killed by SIGSEGV"
        return str(exc)
    text = "".join(traceback.format_exception_only(type(exc), exc)).strip().splitlines()
    return text[-1] if text else type(exc).__name__


def connect(scheduler: str):
    """A Dask client for the scheduler at this address, or a one-line error."""
    try:
        from distributed import Client
    except ImportError:
        raise ConfigError("--scheduler needs dask: pip install 'mlrl[dask]'") from None
    # a lost scheduler is said in one line (execute's outcome), not in distributed's logs
    for name in ["distributed", "tornado", *logging.root.manager.loggerDict]:
        if name.split(".")[0] in ("distributed", "tornado"):    # tornado: distributed's comms
            logging.getLogger(name).setLevel(logging.CRITICAL)
    import dask
    from dask.utils import parse_timedelta

    # how long to keep trying a scheduler that is not (yet) there: 10 s, or Dask's own config
    # key mlrl.scheduler-timeout (e.g. DASK_MLRL__SCHEDULER_TIMEOUT=60s for a slow start)
    setting = dask.config.get("mlrl.scheduler-timeout", "10s")
    try:
        timeout = parse_timedelta(setting, "s")
    except (KeyError, ValueError, TypeError):
        timeout = None
    if timeout is None or not timeout > 0:
        raise ConfigError(f"Dask's config mlrl.scheduler-timeout: a duration such as 10s or "
                          f"1m, got {setting!r}")
    try:
        return Client(scheduler, timeout=timeout)
    except (OSError, TimeoutError, ValueError) as e:
        reason = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise ConfigError(f"--scheduler {scheduler}: cannot reach a Dask scheduler ({reason})") from None


class _TrialCounter:
    """Advances the bar by trials as workers report them, and by the rest of a job (or unit)
    when it ends; reports that arrive after it ended are ignored, so nothing counts twice."""

    def __init__(self, progress, bar):
        self.progress, self.bar = progress, bar
        self.reported: dict[str, int] = {}
        self.ended: set[str] = set()
        self.lock = threading.Lock()

    def report(self, name: str, n: int) -> None:
        with self.lock:
            if name in self.ended:
                return
            self.reported[name] = self.reported.get(name, 0) + n
        self.progress.advance(self.bar, n)

    def end(self, job: Job | Unit) -> None:
        with self.lock:
            self.ended.add(job.name)
            rest = job.n_trials - self.reported.pop(job.name, 0)
        self.progress.advance(self.bar, rest)



def _run_here(jobs: list[Job], out: Path, counter: _TrialCounter, finished, outcome: Outcome,
              steps: Steps):
    """The jobs in this process, one after another; a thread writes each job's parts while the
    next one computes (alongside it where its compiled loop releases the GIL), at most one job
    behind. Ctrl-C stops the computing, not the writing: every job computed is kept."""

    def report(job: Job, write: cf.Future) -> None:
        try:
            finished(job, write.result(), None)
        except Exception as e:  # noqa: BLE001 - a failing job must not stop the others
            finished(job, None, e)

    pending: list[tuple[Job, cf.Future]] = []
    with cf.ThreadPoolExecutor(max_workers=1) as writer:
        try:
            for job in jobs:
                try:
                    tables = steps.compute(job, str(out),
                                           lambda n, name=job.name: counter.report(name, n))
                except Exception as e:  # a failing job must not stop the others
                    finished(job, None, e)
                    continue
                while pending and (pending[0][1].done() or len(pending) > 1):
                    report(*pending.pop(0))
                pending.append((job, writer.submit(steps.write, job, str(out), tables)))
        except KeyboardInterrupt:
            outcome.interrupted = True
        for job, write in pending:
            report(job, write)


def _run_local(jobs: list[Job], pool: WorkerPool, counter: _TrialCounter, finished,
               outcome: Outcome) -> None:
    """The jobs on local worker processes (WorkerPool: a dead worker costs only its own job,
    retried once). Ctrl-C ends the workers at once: finished units are on disk, unfinished
    parts were never renamed."""
    try:
        pool.run(jobs, lambda job, n: counter.report(job.name, n), finished)
    except KeyboardInterrupt:
        outcome.interrupted = True


def _run_dask(jobs: list[Job], out: Path, client, finished, outcome: Outcome,
              run: Callable) -> None:
    """The jobs on a Dask cluster, through its concurrent.futures API: a lost worker's tasks
    are distributed's to retry."""
    executor = client.get_executor(pure=False)
    futures = {executor.submit(run, job, str(out.resolve())): job for job in jobs}
    try:
        for fut in cf.as_completed(futures):
            try:
                finished(futures[fut], fut.result(), None)
            except cf.CancelledError as e:
                if client.status == "running":
                    finished(futures[fut], None, e)
                    continue
                # the client closed: the scheduler went away, and with it every job not done
                outcome.scheduler_lost = str(client.scheduler.address)
                for other in futures:
                    other.cancel()
                return
            except Exception as e:  # noqa: BLE001 - a failing job must not stop the others
                finished(futures[fut], None, e)
    except KeyboardInterrupt:
        outcome.interrupted = True
        for fut in futures:
            fut.cancel()
        return
    executor.shutdown(wait=True)


def trials_on_disk(units: list[Unit], out: Path, note=None) -> dict[str, int]:
    """The trials each unit has done already (by name; absent: none), its files checked: a
    saved agent of another unit is refused in one line (ForeignAgent), a unit whose agent or
    trials part is truncated or corrupt is run again from its first trial (`note(line)` is told).
    A unit done to more trials than its config asks is refused in one line: a run only ever
    adds trials."""
    done = {}
    for unit in units:
        try:
            n = unit_trials(out, unit.name)
            if n:
                check_unit_files(out, unit.name, unit.learner, list(unit.seeds), n)
        except ForeignAgent:
            raise
        except ResultsError as e:
            if note is not None:
                note(f"{e}; {unit.describe()} runs again from its first trial")
            n = 0
        if n > unit.point.config.trials:
            raise ConfigError(f"trials: {unit.point.config.trials} is fewer than the {n} already "
                              f"in {out} ({unit.describe()}); a run only adds trials: use "
                              "another --out")
        if n:
            done[unit.name] = n
    return done


def execute(units: list[Unit], out: Path, *, workers: int = 2, client=None,
            console: Console | None = None, done: dict[str, int] | None = None,
            checkpoint: float = 0.0) -> Outcome:
    """Run the units not yet on disk to their config's trials, continuing those done to fewer
    (`done`, trials_on_disk's, read before the folder was claimed); `client`, a Dask client,
    runs them on its cluster; each unit writes its trials and agent about every `checkpoint`
    seconds of its compute (0: at its end only)."""
    console = console or Console(stderr=True)
    remove_stale_temporaries(out)
    done = trials_on_disk(units, out) if done is None else done
    todo = [u for u in units if done.get(u.name, 0) != u.point.config.trials]
    names = {u.name for u in todo}
    outcome = Outcome(total=len(units), skipped=len(units) - len(todo),
                      rates=[read_window_rates(u, out) for u in units if u.name not in names])
    if outcome.skipped:
        console.print(f"[dim]{outcome.skipped} of {len(units)} units already complete, skipped[/]")
    continued = sorted({done[u.name] for u in todo if u.name in done})
    outcome.continued = sum(u.name in done for u in todo)
    if outcome.continued:
        console.print(f"{outcome.continued} of {len(units)} units continued from their saved "
                      f"agents (from {', '.join(f'{n:,}' for n in continued)} trials)")
    if not todo:
        return outcome
    warm_up(todo)
    note = (f", {outcome.continued} continued from {', '.join(f'{n:,}' for n in continued)}"
            if outcome.continued else "")
    run_jobs(plan_jobs(todo, done, checkpoint), out, outcome, TRAINING, workers=workers, client=client,
             console=console, note=note)
    return outcome


def run_jobs(jobs: list, out: Path, outcome: Outcome, steps: Steps, *, workers: int, client,
             console: Console, note: str = "") -> None:
    """Jobs (anything with `units`, `name` and `n_trials`) done by `steps` in this process, on
    local workers or on a Dask cluster, with a progress bar of their trials (its description
    ends with `note`); each unit's result or error goes to `outcome` as its job ends."""
    n_units = sum(len(job.units) for job in jobs)
    columns = [TextColumn("[progress.description]{task.description}"), BarColumn(),
               MofNCompleteColumn(), TextColumn("trials"), TimeElapsedColumn(),
               TextColumn("ETA"), TimeRemainingColumn()]
    with contextlib.ExitStack() as stack:
        pool = None
        if workers > 1 and client is None:   # forked before the progress bar's thread starts
            pool = WorkerPool(workers, steps.run, (str(out.resolve()),))
            stack.callback(pool.stop)
            pool.start(len(jobs))
        progress = stack.enter_context(Progress(*columns, console=console, transient=False))
        bar = progress.add_task(f"units 0/{n_units}{note}", total=sum(j.n_trials for j in jobs))
        counter = _TrialCounter(progress, bar)

        def finished(job, done, error: BaseException | None):
            """`done`: per unit (rates, error) from run_job; `error`: the job's, if it failed
            as a whole."""
            done = done or [(None, error)] * len(job.units)
            for unit, (rates, unit_error) in zip(job.units, done):
                if unit_error is None:
                    outcome.done += 1
                    outcome.rates.append(rates)
                else:
                    message = _last_line(unit_error)
                    if all(message != m for _, m in outcome.failed):  # each error said once
                        progress.console.print(f"[red]failed:[/] {escape(unit.describe())}: "
                                           f"{escape(message)}")
                    outcome.failed.append((unit, message))
            counter.end(job)
            progress.update(bar, description=f"units {outcome.done + len(outcome.failed)}/"
                                             f"{n_units}{note}")

        if pool is not None:
            _run_local(jobs, pool, counter, finished, outcome)
        elif client is None:
            _run_here(jobs, out, counter, finished, outcome, steps)
        else:
            _run_dask(jobs, out, client, finished, outcome, steps.run)
