"""The `mlrl` command line: train, sweep, plot, report, render. It parses, calls and prints; the
work is done below it (experiments, analysis, the task kinds). `python -m mlrl_cli` runs it too.
"""
from __future__ import annotations

import functools
import sys
from pathlib import Path
from typing import Optional

import typer
from rich.table import Table

from mlrl_cli import tasks
from mlrl_cli.cli_output import escape, make_console, print_tables
from mlrl_cli.cli_plot import plot, report, results_folder
from mlrl_cli.cli_render import render
from mlrl_cli.errors import ConfigError
from mlrl_cli.lifeline import interrupted_exit_code, stop_on_sigterm

# help as plain text: rich markup would take '[default: ...]' or '[s]' for style tags
app = typer.Typer(add_completion=False, no_args_is_help=True, rich_markup_mode=None,
                  help="Multi-layered reinforcement learning (MLRL): train, sweep, plot.")
console = make_console(stderr=True)
out_console = make_console()


@app.callback()
def _root():
    """Multi-layered reinforcement learning (MLRL): train, sweep, plot."""


SetOption = typer.Option(None, "--set", help="Override a field: dotted.key=value (repeatable).")
CheckpointOption = typer.Option(
    30.0, metavar="SECONDS", help="A unit writes its trials and agent about every SECONDS of "
    "its compute; a killed run's rerun goes on from there (0: at the unit's end only).")


def user_errors(fn):
    """A user's mistake is one line on stderr and exit code 2, never a traceback."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except ConfigError as e:
            console.print(f"[bold red]error:[/] {escape(str(e))}", highlight=False)
            raise typer.Exit(2)

    return wrapper


def train(
    config: Path = typer.Argument(..., help="Experiment config (YAML)."),
    out: Optional[Path] = typer.Option(None, help="Results folder [default: results/<name>]."),
    set_: Optional[list[str]] = SetOption,
    workers: int = typer.Option(2, help="Local worker processes."),
    checkpoint: float = CheckpointOption,
    learner: Optional[list[str]] = typer.Option(
        None, "--learner", help="Run (or continue) only this learner (repeatable); the others "
        "keep the trials they have [default: all]."),
):
    """Run every learner of one config on every seed; write parquet results."""
    from mlrl_cli.config import load_experiment
    from mlrl_cli.experiments.runner import Point
    from mlrl_cli.schema import to_yaml

    cfg = load_experiment(config, set_ or [])
    out = out or Path("results") / cfg.name
    _run([Point(cfg)], out, "train", to_yaml(cfg), workers, None, ["learner"], learners=learner,
         checkpoint=checkpoint)


def sweep(
    sweep_file: Path = typer.Argument(..., metavar="SWEEP", help="Sweep config (YAML)."),
    out: Optional[Path] = typer.Option(None, help="Results folder [default: results/<name>]."),
    workers: int = typer.Option(2, help="Local worker processes."),
    scheduler: Optional[str] = typer.Option(
        None, help="Address of a Dask scheduler (tcp://host:port) to run the units on instead."),
    set_: Optional[list[str]] = SetOption,
    checkpoint: float = CheckpointOption,
):
    """Run a grid of configs x learners x seeds, in parallel and resumable."""
    from mlrl_cli.experiments.sweep import load_sweep, sweep_yaml
    from mlrl_cli.results import SWEEP
    from mlrl_cli.schema import to_yaml

    spec, base, points = load_sweep(sweep_file, set_ or [])
    out = out or Path("results") / spec.name
    _run(points, out, "sweep", to_yaml(base), workers, scheduler,
         list(spec.grid) + ["learner"], extra_files={SWEEP: sweep_yaml(spec, base)},
         checkpoint=checkpoint)


def _run(points, out: Path, run: str, resolved_yaml: str, workers: int,
         scheduler: Optional[str], by: list[str], extra_files: dict[str, str] | None = None,
         learners: Optional[list[str]] = None, checkpoint: float = 0.0):
    """Run the plan, then print what became of it: interrupted, failed units, or the summary
    (of the learners run: `learners`, or all)."""
    from mlrl_cli.experiments.plan import run_plan

    outcome = run_plan(points, out, run, resolved_yaml, workers, scheduler, console, extra_files,
                       learners, checkpoint)
    if outcome.interrupted:
        console.print(f"[yellow]interrupted[/]: {outcome.done} units finished in this run are kept, "
                      "the others' last checkpoints too; rerun the same command to resume")
        raise typer.Exit(interrupted_exit_code())    # the workers are already stopped
    if outcome.scheduler_lost:
        console.print(f"[bold red]error:[/] the Dask scheduler at {outcome.scheduler_lost} went "
                      f"away; the {outcome.done} units finished before are kept: rerun the same "
                      "command when it is back", highlight=False, soft_wrap=True)
        raise typer.Exit(1)
    if outcome.failed:
        print_tables(console, failure_table(outcome.failed, outcome.total))
        console.print("rerun the same command to retry only the failed units")
        raise typer.Exit(1)
    from mlrl_cli.analysis.rates import measure_rates

    cfg = points[0].config
    kind = tasks.get(cfg.task.kind)
    if cfg.summary_window > cfg.trials:
        console.print(f"[yellow]note[/]: summary_window {cfg.summary_window:,} is longer than the "
                      f"run's {cfg.trials:,} {kind.trial}s: its first and last windows are the "
                      "whole run", highlight=False, soft_wrap=True)
    window = min(cfg.summary_window, cfg.trials)
    shown = [n for n in cfg.learners if not learners or n in learners]
    print_summary(window, by, shown, kind.rate, outcome.rates, kind.trial)
    for measure in kind.measures:    # the return, read back from the folder just written
        rates = [r for r in measure_rates(out, measure) if r["learner"] in shown]
        print_summary(window, by, shown, measure, rates, kind.trial, digits=2)
    # e.g. a classic POMDP's exact levels; whole in a log, like the summary's
    print_tables(out_console, *kind.train_tables(out))
    if outcome.continued:    # the same tables as a straight run's, so said beside them
        console.print(f"{outcome.continued} of {outcome.total} units were continued from their "
                      f"saved agents; the tables are of every {kind.trial} of the run")
    console.print(f"results in [bold]{escape(str(out))}[/]", highlight=False)


def failure_table(failed, total: int) -> Table:
    """The failed units, one row per distinct error with the units it hit."""
    by_error: dict[str, list] = {}
    for unit, err in failed:
        by_error.setdefault(err, []).append(unit.describe())
    table = Table(title=f"{len(failed)} of {total} units failed")
    table.add_column("error")
    table.add_column("units")
    for err, units in by_error.items():
        shown = "; ".join(units[:10]) + (f"; and {len(units) - 10} more" if len(units) > 10 else "")
        table.add_row(err, shown)
    return table


def print_summary(window: int, by: list[str], learners, what: str, rates,
                  trial: str = "trial", digits: int = 3) -> None:
    """`what` over the first and last `window` trials (`trial`: the kind's word for one), mean
    ± std over seeds, per row of `by`, from per-seed `rates` (window_rates' columns)."""
    from mlrl_cli.analysis.rates import fmt_mean_std, sort_key, summarize_rates

    summary = summarize_rates(rates, by)
    order = list(learners)  # by the swept values, then the learners in the config's order
    summary.sort(key=lambda row: sort_key(tuple(order.index(row[c]) if c == "learner" else row[c]
                                                for c in by)))
    table = Table(title=f"{what}, mean ± std over seeds (first / last {window:,} {trial}s)")
    for col in by:
        table.add_column(col)
    table.add_column("seeds", justify="right")
    table.add_column(f"first {window:,}", justify="right")
    table.add_column(f"last {window:,}", justify="right")
    for d in summary:
        table.add_row(*[str(d[c]) for c in by], str(d["seeds"]),
                      fmt_mean_std(d["early_mean"], d["early_std"], digits),
                      fmt_mean_std(d["late_mean"], d["late_std"], digits))
    print_tables(out_console, table)


def eval_(
    folder: Path = typer.Argument(..., metavar="DIR", help="Results folder of mlrl train or sweep."),
    learner: Optional[list[str]] = typer.Option(
        None, "--learner", help="Evaluate only this learner (repeatable) [default: all]."),
    trials: Optional[int] = typer.Option(
        None, min=1, help="Fresh trials per seed [default: the config's summary_window]."),
    epsilon: float = typer.Option(0.0, min=0.0, max=1.0,
                                  help="Exploration while evaluating (0: greedy)."),
    max_steps: Optional[int] = typer.Option(
        None, min=1, help="Step limit of a trial, for a task without one of its own (a greedy "
        "policy may loop) [default: the task's]."),
    workers: int = typer.Option(2, min=1, help="Local worker processes."),
):
    """Run every saved agent (and reference) with learning off on fresh trials; write
    DIR/eval.parquet and print each learner's success rate and mean return."""
    from mlrl_cli.analysis.evaluation import eval_console, eval_frame
    from mlrl_cli.experiments.evaluate import evaluate
    from mlrl_cli.plots.load import reference_names
    from mlrl_cli.results import EVAL, read_config, read_grid

    folder = results_folder(folder, "")
    outcome, units = evaluate(folder, learner, trials, epsilon, max_steps=max_steps,
                              workers=workers, console=console)
    if outcome.interrupted:
        console.print(f"[yellow]interrupted[/]: {outcome.done} units evaluated in this run are "
                      "kept; rerun the same command to resume")
        raise typer.Exit(interrupted_exit_code())
    if outcome.failed:
        print_tables(console, failure_table(outcome.failed, outcome.total))
        raise typer.Exit(1)
    by = read_grid(folder) + ["learner"]
    cfg = units[0].point.config
    n = trials or cfg.summary_window
    how = "greedy" if epsilon == 0 else f"epsilon {epsilon:g}"
    table = eval_console(eval_frame(outcome.rates, by, list(cfg.learners),
                                    reference_names(read_config(folder))),
                         tasks.get(cfg.task.kind).rate,
                         f"evaluation, learning off, {how}: {n:,} trials per seed")
    print_tables(out_console, table)
    console.print(f"evaluation in [bold]{escape(str(Path(folder) / EVAL))}[/]", highlight=False)


def schema(
    sweep: bool = typer.Option(False, "--sweep", help="The schema of a sweep file instead."),
):
    """Print the JSON Schema of an experiment config (or of a sweep file), for editors."""
    import json

    from mlrl_cli.config import json_schema

    out_console.file.write(json.dumps(json_schema(sweep), indent=1) + "\n")


COMMANDS = (train, sweep, eval_, plot, report, render, schema)
"""Every command, registered the one way: by its function's name, user errors exit with code 2."""
for _command in COMMANDS:   # the command list shows each docstring's first paragraph whole
    app.command(name=_command.__name__.rstrip("_"),
                short_help=" ".join((_command.__doc__ or "").split("\n\n")[0].split()))(
        user_errors(_command))


def main():
    """The `mlrl` command (console script, `python -m mlrl_cli`)."""
    stop_on_sigterm()    # SIGTERM (kill, a batch system, the OOM killer's warning) as Ctrl-C
    app()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
