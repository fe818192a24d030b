"""`mlrl eval`'s numbers: per learner (and swept values), each measure's mean over seeds with
its 95% bootstrap interval over seeds (plots.stats, as every interval of the project), for
`mlrl eval` to print and for `mlrl plot` and `mlrl report` to show beside the online rates."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from mlrl_cli.analysis.rates import sort_key
from mlrl_cli.plots.load import read_eval_scores, reference_names
from mlrl_cli.plots.stats import estimate, mean, merged_seed_scores
from mlrl_cli.results import EVAL_MEASURES, Columns, read_config
from mlrl_cli.tasks.kind import SummaryExtra

MEASURES = EVAL_MEASURES


def summarize_eval(scores: list[Columns], by: list[str]) -> list[dict]:
    """Per value of `by`: seeds, the trials trained (lowest and highest), the fewest trials a
    seed was evaluated on and, for each of MEASURES, (mean, low, high) over the seeds' scores,
    the seeds in their order."""
    groups: dict[str, list[Columns]] = {}
    for s in scores:
        groups.setdefault(repr([s[c] for c in by]), []).append(s)
    rows = []
    for group in sorted(groups.values(), key=lambda g: sort_key(tuple(g[0][c] for c in by))):
        seeds, values = merged_seed_scores(group, MEASURES)
        trained = [g["trained"] for g in group]
        row = {**{c: group[0][c] for c in by}, "seeds": len(seeds),
               "trained": (min(trained), max(trained)),
               "evaluated": min(g["evaluated"] for g in group)}
        for measure in MEASURES:
            row[measure] = estimate((values[measure],), mean)
        rows.append(row)
    return rows


def fmt_interval(point: float, low: float, high: float, spec: str = ".3f") -> str:
    """`mean [low, high]`, each as `spec` formats it (the mean alone without an interval)."""
    if not np.isfinite(low):
        return f"{point:{spec}}"
    return f"{point:{spec}} [{low:{spec}}, {high:{spec}}]"


def fmt_return(point: float, low: float, high: float) -> str:
    """A mean return and its interval with the same decimals, 4 significant digits for the
    largest of them (74.00 [66.71, 81.35], -124.9 [-126.2, -123.5]); 3 decimals below 1."""
    largest = max((abs(v) for v in (point, low, high) if np.isfinite(v)), default=0.0)
    digits = int(np.floor(np.log10(largest))) + 1 if largest >= 1 else 1
    return fmt_interval(point, low, high, f".{max(0, 4 - digits)}f")


EVAL_CSV = "eval.csv"


def eval_table(folder: Path):
    """The folder's evaluation summarised (eval_frame), or None if it has none."""
    read = read_eval_scores(folder)
    if read is None:
        return None
    scores, by = read
    config = read_config(folder)
    return eval_frame(scores, by, list(config.get("learners", {})), reference_names(config))


def eval_frame(scores: list[Columns], by: list[str], learners: list[str],
               references: list[str] = ()):
    """summarize_eval as a DataFrame: a row per value of `by`, the learners in their order;
    `learns` is False for `references` (fixed controllers: they train on nothing)."""
    import pandas as pd

    rows = summarize_eval(scores, by)
    rows.sort(key=lambda row: learners.index(row["learner"]) if row["learner"] in learners else 0)
    return pd.DataFrame([{**{c: row[c] for c in by}, "seeds": row["seeds"],
                          "trained": row["trained"][1],
                          "learns": row["learner"] not in references,
                          "evaluated": row["evaluated"],
                          **{f"{m}{suffix}": value for m in MEASURES
                             for suffix, value in zip(("", "_lo", "_hi"), row[m])}}
                         for row in rows])


OWN_COLUMNS = ("seeds", "trained", "learns", "evaluated")
"""eval_frame's columns beside those it is grouped by and the measures'."""


def _eval_cells(table, rate: str, short: bool = False
                ) -> tuple[list[str], list[list[str]], list[str]]:
    """The evaluation table's head, its rows as text, and the columns it is grouped by;
    `short`: the terminal's narrower head."""
    by = [c for c in table.columns if c not in OWN_COLUMNS and not c.startswith(MEASURES)]
    head = [*by, "seeds", *(("trained", "per seed") if short else
                            ("trials trained", "trials a seed")), rate, "mean return"]
    not_trained = "–" if short else "– (a reference)"
    rows = [[*(str(r[c]) for c in by), str(r["seeds"]),
             f"{r['trained']:,}" if r["learns"] else not_trained, f"{r['evaluated']:,}",
             fmt_interval(r["success"], r["success_lo"], r["success_hi"]),
             fmt_return(r["return"], r["return_lo"], r["return_hi"])]
            for _, r in table.iterrows()]
    return head, rows, by


def eval_markdown(table, rate: str) -> list[str]:
    """The evaluation table in markdown: mean [95% bootstrap interval over seeds]."""
    head, rows, _ = _eval_cells(table, rate)
    return [f"| {' | '.join(head)} |", "|" + "---|" * len(head),
            *(f"| {' | '.join(row)} |" for row in rows)]


def eval_extra(folder: Path, rate: str) -> SummaryExtra | None:
    """`mlrl plot`'s table of the folder's evaluation (eval.csv and a section of summary.md),
    None if it was never evaluated."""
    table = eval_table(folder)
    if table is None:
        return None
    return SummaryExtra(EVAL_CSV, table, console=eval_console(table, rate), markdown=[
        "## Evaluation (`mlrl eval`: learning off, fresh trials)", "",
        *eval_markdown(table, rate), "",
        "Mean over seeds [95% bootstrap interval over seeds] of each seed's rate and mean "
        "return over its evaluation trials."])


def eval_console(table, rate: str, title: str = "evaluation (mlrl eval: learning off)"):
    """The evaluation table as `mlrl plot` and `mlrl eval` print it."""
    from rich.table import Table

    head, rows, by = _eval_cells(table, rate, short=True)
    out = Table(title=title, caption="mean [95% bootstrap interval over seeds]; per seed: "
                "the trials each seed was evaluated on")
    for i, c in enumerate(head):       # what was run is never cut short: the numbers wrap
        out.add_column(c, justify="left" if i < len(by) else "right", no_wrap=i < len(by))
    for row in rows:
        out.add_row(*row)
    return out


def eval_section(folder: Path, rate: str) -> list[str]:
    """The report's lines on a folder's evaluation ([] if it has none)."""
    table = eval_table(folder)
    if table is None:
        return []
    why = ("The online rates above include exploration and learning; these are what each "
           "policy has learned, run as it is" if table["learns"].any() else
           "References do not learn: this is a fresh run of them, as `mlrl eval` runs the "
           "learners")
    return [f"### Evaluation of `{folder}` (`mlrl eval`: learning off, fresh trials)", "",
            f"{why}. Mean over seeds [95% bootstrap interval over seeds] of each seed's rate and "
            "mean return over its evaluation trials.", "", *eval_markdown(table, rate), ""]
