"""A results folder, read as its task kind reads it: the trials (mlrl_cli.plots.load) and what
the kind reads beyond them (TaskKind.results: the capture task's D_1)."""
from __future__ import annotations

from pathlib import Path

from mlrl_cli import tasks
from mlrl_cli.errors import ResultsError
from mlrl_cli.plots.load import Results, open_results, read_trials
from mlrl_cli.results import CONFIG


def load_results(folder: Path) -> Results:
    res = open_results(folder)
    if res.kind not in tasks.names():
        raise ResultsError(f"{res.folder / CONFIG}: task.kind: {res.kind or 'missing'} is not a "
                           f"task kind (they are {', '.join(tasks.names())})")
    kind = tasks.get(res.kind)
    return kind.results(read_trials(res, kind.curve_windows))
