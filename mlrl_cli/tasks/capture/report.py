"""The capture task's part of the reproduction report: the experiments of paper.yaml and
sigma015.yaml and the σ² sweep, each with its figures, statistics and the paper's claims judged,
and the claims at a glance across them."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from mlrl_cli.errors import ResultsError
from mlrl_cli.plots.names import SWEEP_STEM, display_name, point_label, short_name, suffix
from mlrl_cli.plots.load import fmt_value, mlrl_learner, read_results
from mlrl_cli.plots.tables import (definitions, display_rows, fig_number, figures_md,
                                   markdown_table, rel, require, summary, summary_window)
from mlrl_cli.plots.verdicts import Verdict, verdict_table
from mlrl_cli.tasks.capture.claims import (UNTOUCHED_MAX, capture_claims, difficulty_claim,
                                           dominance_claims, observations)
from mlrl_cli.tasks.capture.config import FIELD_LABELS, PAPER_WINDOWS, RATE, REPORT_INPUTS
from mlrl_cli.tasks.capture.dominance import (CaptureResults, dominance_definitions,
                                              dominance_rows, dominance_summary)
from mlrl_cli.tasks.kind import ReportPart

JUDGING = ("A bound (SARSA1 ≤ Reference 1) is supported unless the learner is shown above it. "
           "A cell never updated has D₁ = 1 (spec): the results record which cells were updated, "
           "the means of D₁ leave the others out, and a region where more than "
           f"{UNTOUCHED_MAX:.0%} of the cells were never updated in any seed is not testable. "
           "The step-by-step claim is judged on D₁ against trials by the test its row states. "
           "There is no correction for the number of checks: of the "
           "dozens of verdicts below, one whose interval barely excludes 0 could flip with other "
           "seeds.")


def load(folders: dict[str, Path | None]) -> dict[str, CaptureResults]:
    """The report's capture folders (REPORT_INPUTS: paper, sigma015, sweep), each required;
    the sweep must be one."""
    results = {}
    for i in REPORT_INPUTS:
        folder = require(folders[i.option], i.producer, i.option)
        res = CaptureResults.read(read_results(folder, PAPER_WINDOWS))
        if i.option == "sweep" and not res.swept:
            raise ResultsError(f"{folder}: not a sweep (no sweep.yaml); produce it with "
                               f"`{i.producer}`")
        results[i.option] = res
    return results


def _setup(res: CaptureResults) -> str:
    t = res.task
    seeds, trials = res.budget(next(iter(res.runs)))
    var = t.get("agent_var")
    parts = [f"L = {t.get('sight_radius')}", f"T = {t.get('steps_per_trial')} steps",
             f"R = {t.get('capture_radius')}", f"Δ = {t.get('robot_step')}",
             f"u = {t.get('agent_mean_step')}"]
    if "task.agent_var" not in res.swept and var is not None:
        parts.append(f"σ² = {var} (σ = {np.sqrt(float(var)):.3g})")
    learners = ", ".join(display_name(n) for n in res.learner_names())
    return (f"Results `{res.folder}` (config `{res.config.get('name')}`): {seeds} seeds × "
            f"{trials:,} trials per learner; learners {learners}; task {', '.join(parts)}.")


def experiment_section(res: CaptureResults, heading: str, drawn, md_dir: Path
                       ) -> tuple[list[str], list[Verdict]]:
    """The section of one experiment (paper.yaml, sigma015.yaml); `drawn`: its figures."""
    point = next(iter(res.runs))
    mlrl = mlrl_learner(res)
    df, dom = summary(res), dominance_summary(res)
    window = summary_window(res)
    verdicts = capture_claims(res, point, mlrl) + dominance_claims(res, point, mlrl)
    head, rows = display_rows(df, res.swept, mlrl, window)
    md = [f"## {heading}", "", _setup(res), "", *observations(res, point), "",
          *figures_md(drawn, md_dir),
          *[f"*{n}*" for n in res.notes + drawn.notes], "", "### Statistics", "",
          markdown_table(head, rows),
          "", *definitions(res, RATE), ""]
    if not dom.empty:
        h, r = dominance_rows(dom, res.swept)
        md += ["### Dominance of the first layer by region", "", markdown_table(h, r), "",
               *dominance_definitions(), ""]
    md += ["### The paper's claims on these results", "", verdict_table(verdicts), ""]
    return md, verdicts


def sweep_section(res: CaptureResults, drawn, md_dir: Path
                  ) -> tuple[list[str], dict[str, list[tuple[str, Verdict]]]]:
    """The section of the σ² sweep; `drawn`: its figures."""
    mlrl = mlrl_learner(res)
    df = summary(res)
    window = summary_window(res)
    sweep_stems = [s for s in drawn.figures if s.startswith(SWEEP_STEM)]
    md = ["## The σ² sweep", "", _setup(res), "", *[f"*{n}*" for n in res.notes], "",
          *figures_md(drawn, md_dir, sweep_stems)]
    per_point = []
    for point in res.runs:
        tail = suffix(res, point)
        links = [f"[{fig_number(f.caption) or f.caption.split(':')[0] or stem.removesuffix(tail)}]"
                 f"({rel(f.paths[0], md_dir)})"
                 for stem, f in drawn.figures.items() if stem.endswith(tail) and tail]
        per_point.append(f"- {point_label(res, point, FIELD_LABELS)}: {', '.join(links)}")
    md += ["Learning curves and dominance at each point:", "", *per_point, ""]
    head, rows = display_rows(df, res.swept, mlrl, window)
    md += ["### Statistics at each point", "", markdown_table(head, rows), "",
           *definitions(res, RATE), ""]
    by_claim: dict[str, list[tuple[str, Verdict]]] = {}   # claim -> [(point label, verdict)]
    rows = []
    for point in res.runs:
        verdicts = capture_claims(res, point, mlrl) + dominance_claims(res, point, mlrl)
        for v in verdicts:
            by_claim.setdefault(v.claim, []).append((_values(res, point), v))
            rows.append([point_label(res, point, FIELD_LABELS), v.claim, f"**{v.verdict}**",
                         v.evidence])
    difficulty = difficulty_claim(res)
    md += ["### How hard the task is against σ²", "", verdict_table(difficulty), "",
           "### The paper's claims at each point", "",
           markdown_table(["point", "claim", "verdict", "evidence (mean [95% CI] over seeds)"],
                          rows), ""]
    for v in difficulty:
        by_claim.setdefault(v.claim, []).append(("", v))
    return md, by_claim


def _values(res: CaptureResults, point) -> str:
    return ", ".join(fmt_value(v) for v in point)


def _overview(exps: dict[str, list[Verdict]],
              sweep: dict[str, list[tuple[str, Verdict]]], names: dict[str, str],
              swept: str) -> list[str]:
    claims = list(dict.fromkeys([v.claim for vs in exps.values() for v in vs] + list(sweep)))
    head = ["claim"] + [names[k] for k in exps] + [f"σ² sweep ({swept})"]
    rows = []
    for claim in claims:
        row = [claim]
        for vs in exps.values():
            row.append(next((v.verdict for v in vs if v.claim == claim), "–"))
        at: dict[str, list[str]] = {}
        for label, v in sweep.get(claim, []):
            at.setdefault(v.verdict, []).append(label)
        row.append("; ".join(f"{k} at {', '.join(labels)}" if any(labels) else k
                             for k, labels in at.items()) or "–")
        rows.append(row)
    return [markdown_table(head, rows), ""]


def report(results: dict[str, CaptureResults], fig_root: Path, md_dir: Path, draw,
           console=None) -> ReportPart:
    var = {k: float(results[k].task.get("agent_var", float("nan"))) for k in ("paper", "sigma015")}
    short = {k: f"σ² = {v:g}" for k, v in var.items()}
    headings = {"paper": f"{short['paper']} (σ = {np.sqrt(var['paper']):.3g}): the paper's σ² "
                         "read literally",
                "sigma015": f"{short['sigma015']} (σ = {np.sqrt(var['sigma015']):.3g}): the "
                            "paper's 0.15 read as σ"}
    sections, verdicts = [], {}
    for key in ("paper", "sigma015"):
        res = results[key]
        if console:
            console.print(f"report: {res.folder}", highlight=False, markup=False)
        drawn = draw(res, fig_root / str(res.config.get("name", key)))
        md, verdicts[key] = experiment_section(res, headings[key], drawn, md_dir)
        sections += md
    sweep = results["sweep"]
    if console:
        console.print(f"report: {sweep.folder}", highlight=False, markup=False)
    drawn = draw(sweep, fig_root / str(sweep.config.get("name", "sweep")))
    sweep_md, sweep_verdicts = sweep_section(sweep, drawn, md_dir)
    glance = _overview(verdicts, sweep_verdicts, short,
                       ", ".join(short_name(k, FIELD_LABELS) for k in sweep.swept))
    return ReportPart(JUDGING, glance, sections + sweep_md)
