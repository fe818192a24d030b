"""The `mlrl` command line: train, sweep, plot."""
from __future__ import annotations

import functools
import os
import sys
from pathlib import Path
from typing import Optional

import typer
from rich.console import Console
from rich.table import Table

from mlrl_cli.config import load_experiment
from mlrl_cli.errors import ConfigError
from mlrl_cli.schema import to_yaml

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="Multi-layered reinforcement learning (MLRL): train, sweep, plot.")
console = Console(stderr=True)
out_console = Console()



@app.callback()
def _root():
    """Multi-layered reinforcement learning (MLRL): train, sweep, plot."""


SetOption = typer.Option(None, "--set", help="Override a field: dotted.key=value (repeatable).")


def user_errors(fn):
    """A user's mistake is one line on stderr and exit code 2, never a traceback."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except ConfigError as e:
            console.print(f"[bold red]error:[/] {e}", highlight=False, soft_wrap=True)
            raise typer.Exit(2)

    return wrapper


def prepare_out(out: Path, units, kind: str, resolved_yaml: str,
                extra_files: dict[str, str] | None = None) -> None:
    """Claim a results folder for this plan, or refuse one written by a different plan."""
    from mlrl_cli.experiments.runner import plan_hash
    from mlrl_cli.results import claim

    claim(out, plan_hash(units), kind, units[0].point.config.name if units else "", len(units),
          resolved_yaml, extra_files)


def run_plan(points, out: Path, kind: str, resolved_yaml: str, workers: int,
             scheduler: Optional[str], by: list[str],
             extra_files: dict[str, str] | None = None) -> None:
    """The one path of train and sweep: plan units, run what is missing, summarise."""
    from mlrl_cli.experiments.execute import connect, execute
    from mlrl_cli.experiments.runner import plan_units

    if workers < 1:
        raise ConfigError(f"--workers: must be >= 1, got {workers}")
    units = plan_units(points)
    client = connect(scheduler) if scheduler else None  # before anything is written
    try:
        prepare_out(out, units, kind, resolved_yaml, extra_files)
        from mlrl_cli import tasks
        from mlrl_cli.experiments.runner import by_kind

        for kind, of_kind in by_kind(points).items():
            tasks.get(kind).prepare(of_kind, out, console)
        outcome = execute(units, out, workers=workers, client=client, console=console)
    finally:
        if client is not None:
            client.close()
    if outcome.interrupted:
        console.print(f"[yellow]interrupted[/]: {outcome.done} units finished in this run are kept; "
                      "rerun the same command to resume")
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(130)  # skip the pool's orderly shutdown: its workers are already stopped
    if outcome.failed:
        table = Table(title=f"{len(outcome.failed)} of {outcome.total} units failed")
        table.add_column("unit")
        table.add_column("error")
        for unit, err in outcome.failed:
            table.add_row(unit.describe(), err)
        console.print(table)
        console.print("rerun the same command to retry only the failed units")
        raise typer.Exit(1)
    cfg = points[0].config
    from mlrl_cli import tasks

    print_summary(out, min(cfg.summary_window, cfg.trials), cfg.trials, by, cfg.learners,
                  tasks.get(cfg.task.kind).rate)
    console.print(f"results in [bold]{out}[/]")


def print_summary(out: Path, window: int, n_trials: int, by: list[str], learners,
                  what: str) -> None:
    from mlrl_cli.analysis import fmt_mean_std, rate_summary, window_filter
    from mlrl_cli.results import TRIALS, read_dataset

    trials = read_dataset(out, TRIALS, columns=by + ["seed", "trial", "success"],
                          filters=window_filter(window, n_trials))
    summary = rate_summary(trials, window, by, n_trials)
    order = list(learners)
    summary = summary.sort_values(
        by, key=lambda col: col.astype(str).map(order.index) if col.name == "learner" else col,
        kind="stable")
    table = Table(title=f"{what}, mean ± std over seeds (first / last {window:,} trials)")
    for col in by:
        table.add_column(col)
    table.add_column("seeds", justify="right")
    table.add_column(f"first {window:,}", justify="right")
    table.add_column(f"last {window:,}", justify="right")
    for d in summary.to_dict("records"):
        table.add_row(*[str(d[c]) for c in by], str(d["seeds"]),
                      fmt_mean_std(d["early_mean"], d["early_std"]),
                      fmt_mean_std(d["late_mean"], d["late_std"]))
    out_console.print(table)


@app.command()
@user_errors
def train(
    config: Path = typer.Argument(..., help="Experiment config (YAML)."),
    out: Optional[Path] = typer.Option(None, help="Results folder [default: results/<name>]."),
    set_: Optional[list[str]] = SetOption,
    workers: int = typer.Option(2, help="Local worker processes."),
):
    """Run every learner of one config on every seed; write parquet results."""
    from mlrl_cli.experiments.runner import Point

    cfg = load_experiment(config, set_ or [])
    out = out or Path("results") / cfg.name
    run_plan([Point(cfg)], out, "train", to_yaml(cfg), workers, None, ["learner"])


@app.command()
@user_errors
def sweep(
    sweep_file: Path = typer.Argument(..., metavar="SWEEP", help="Sweep config (YAML)."),
    out: Optional[Path] = typer.Option(None, help="Results folder [default: results/<name>]."),
    workers: int = typer.Option(2, help="Local worker processes."),
    scheduler: Optional[str] = typer.Option(
        None, help="Address of a Dask scheduler (tcp://host:port) to run the units on instead."),
    set_: Optional[list[str]] = SetOption,
):
    """Run a grid of configs x learners x seeds, in parallel and resumable."""
    import yaml

    from mlrl_cli.experiments.sweep import load_sweep
    from mlrl_cli.results import SWEEP

    spec, base, points = load_sweep(sweep_file, set_ or [])
    out = out or Path("results") / spec.name
    resolved = to_yaml(base)
    sweep_yaml = yaml.safe_dump({"name": spec.name, "grid": spec.grid,
                                 "learners": list(base.learners), "seeds": base.seeds},
                                sort_keys=False)
    run_plan(points, out, "sweep", resolved, workers, scheduler, list(spec.grid) + ["learner"],
             extra_files={SWEEP: sweep_yaml})


def _register_commands() -> None:
    """Commands written in their own modules, wrapped so user errors exit with code 2."""
    from mlrl_cli.cli_plot import plot, report
    from mlrl_cli.cli_render import render

    for fn in (plot, report, render):
        app.command(name=fn.__name__)(user_errors(fn))


_register_commands()


def main():  # pragma: no cover - console entry for `python -m mlrl_cli`
    app()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
