"""docs/reproduction.md: the figures, the tables and the paper's claims, each judged by code
(plots.claims) from the results of capture paper.yaml, sigma015.yaml, the σ² sweep and, when it has
been run, guiding paper.yaml."""
from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np

from mlrl_cli.plots import claims as cl
from mlrl_cli.plots.draw import draw_results, suffix
from mlrl_cli.plots.figures import display_name, point_label, short_name
from mlrl_cli.plots.guiding import (guiding_definitions, guiding_observations, guiding_rows,
                                    guiding_setup, guiding_summary, still_rising)
from mlrl_cli.plots.load import Results, fmt_value, load_results, mlrl_learner
from mlrl_cli.plots.summary import (definitions, display_rows, dominance_definitions,
                                    dominance_rows, dominance_summary, markdown_table, summary,
                                    summary_window)
from mlrl_cli.errors import ResultsError
from mlrl_cli.results import has_results

# What produces each results folder the report needs.
PRODUCERS = {
    "paper": "mlrl train configs/capture/paper.yaml",
    "sigma015": "mlrl train configs/capture/sigma015.yaml",
    "sweep": "mlrl sweep configs/capture/sigma-sweep.yaml",
    "guiding": "mlrl train configs/guiding/paper.yaml",
}
GUIDING_HEADING = "The guiding task (paper 4.2, Fig. 8)"
REPORT_COMMAND = "mlrl report"


def require(folder: Path, key: str) -> Results:
    folder = Path(folder)
    if not has_results(folder):
        raise ResultsError(f"{folder}: no results there; produce them with `{PRODUCERS[key]}`"
                           + (f" (or pass --{key} FOLDER)"))
    res = load_results(folder)
    if key == "sweep" and not res.swept:
        raise ResultsError(f"{folder}: not a sweep (no sweep.yaml); produce it with "
                           f"`{PRODUCERS[key]}`")
    return res


def guiding_results(folder: Path | None) -> tuple[Results | None, str]:
    """The guiding results, or None and the one sentence that says what produces them: the
    report is whole without them (the capture folders, by contrast, are required)."""
    make = f"`{PRODUCERS['guiding']}` produces them (then rerun `{REPORT_COMMAND}`)"
    if folder is None:
        return None, f"No guiding results were given (--guiding FOLDER); {make}."
    folder = Path(folder)
    if not folder.is_dir():
        return None, f"No guiding results in `{folder}`: {make}."
    if not has_results(folder):
        return None, (f"`{folder}` holds no guiding trials yet (a run in progress, or not "
                      f"started): {make}.")
    res = load_results(folder)
    if res.kind != "guiding" or res.swept:
        raise ResultsError(f"{folder}: not the results of one guiding experiment (task.kind "
                           f"{res.kind!r}{', a sweep' if res.swept else ''}); produce them with "
                           f"`{PRODUCERS['guiding']}` (or pass --guiding FOLDER)")
    return res, ""


def _fig_number(caption: str) -> str:
    """'Fig. 5' from 'Fig. 5. Capture rate, ...'; '' for a figure the paper does not have."""
    m = re.match(r"Fig\. \d+", caption)
    return m.group(0) if m else ""


def _rel(path: Path, start: Path) -> str:
    return Path(os.path.relpath(path, start)).as_posix()


def _verdict_table(verdicts: list[cl.Verdict]) -> str:
    return markdown_table(["claim", "verdict", "evidence (mean [95% CI] over seeds)"],
                          [[v.claim, f"**{v.verdict}**", v.evidence] for v in verdicts])


def _setup(res: Results) -> str:
    t = res.task
    seeds, trials = res.budget(next(iter(res.success)))
    var = t.get("agent_var")
    parts = [f"L = {t.get('sight_radius')}", f"T = {t.get('steps_per_trial')} steps",
             f"R = {t.get('capture_radius')}", f"Δ = {t.get('robot_step')}",
             f"u = {t.get('agent_mean_step')}"]
    if "task.agent_var" not in res.swept and var is not None:
        parts.append(f"σ² = {var} (σ = {np.sqrt(float(var)):.3g})")
    learners = ", ".join(display_name(n) for n in res.learner_names())
    return (f"Results `{res.folder}` (config `{res.config.get('name')}`): {seeds} seeds × "
            f"{trials:,} trials per learner; learners {learners}; task {', '.join(parts)}.")


def _figures_md(drawn, fig_dir: Path, md_dir: Path, stems: list[str] | None = None) -> list[str]:
    lines = []
    for stem, f in drawn.figures.items():
        if stems is not None and stem not in stems:
            continue
        png = next(p for p in f.paths if p.suffix == ".png")
        lines += [f"![{f.caption or stem}]({_rel(png, md_dir)})", ""]
    return lines


# The stems draw_results gives its figures: the report's figure folders hold only these.
FIGURE_STEMS = ("capture_rate_ma*", "dominance_*", "late_capture_rate_vs_*", "success_rate*")


def _redraw(res: Results, fig_dir: Path):
    """Draw into fig_dir after removing the figures an earlier build left there, so that a
    figure of results no longer present cannot linger beside the new ones."""
    for pattern in FIGURE_STEMS:
        for old in fig_dir.glob(f"{pattern}.png"):
            old.unlink()
    return draw_results(res, fig_dir, ("png",))


def experiment_section(res: Results, heading: str, fig_dir: Path, md_dir: Path
                       ) -> tuple[list[str], list[cl.Verdict]]:
    point = next(iter(res.success))
    mlrl = mlrl_learner(res)
    drawn = _redraw(res, fig_dir)
    df, dom = summary(res), dominance_summary(res)
    window = summary_window(res)
    verdicts = cl.capture_claims(res, point, mlrl) + cl.dominance_claims(res, point, mlrl)
    head, rows = display_rows(df, res.swept, mlrl, window)
    md = [f"## {heading}", "", _setup(res), "", *cl.observations(res, point), "",
          *_figures_md(drawn, fig_dir, md_dir),
          *[f"*{n}*" for n in res.notes + drawn.notes], "", "### Statistics", "",
          markdown_table(head, rows),
          "", *definitions(res), ""]
    if not dom.empty:
        h, r = dominance_rows(dom, res.swept)
        md += ["### Dominance of the first layer by region", "", markdown_table(h, r), "",
               *dominance_definitions(res), ""]
    md += ["### The paper's claims on these results", "", _verdict_table(verdicts), ""]
    return md, verdicts


def sweep_section(res: Results, fig_dir: Path, md_dir: Path
                  ) -> tuple[list[str], dict[str, list[cl.Verdict]]]:
    mlrl = mlrl_learner(res)
    drawn = _redraw(res, fig_dir)
    df = summary(res)
    window = summary_window(res)
    sweep_stems = [s for s in drawn.figures if s.startswith("late_capture_rate_vs_")]
    md = ["## The σ² sweep", "", _setup(res), "", *[f"*{n}*" for n in res.notes], "",
          *_figures_md(drawn, fig_dir, md_dir, sweep_stems)]
    per_point = []
    for point in res.success:
        tail = suffix(res, point)
        links = [f"[{_fig_number(f.caption) or stem.removesuffix(tail)}]"
                 f"({_rel(f.paths[0], md_dir)})"
                 for stem, f in drawn.figures.items() if stem.endswith(tail) and tail]
        per_point.append(f"- {point_label(res, point)}: {', '.join(links)}")
    md += ["Learning curves and dominance at each point:", "", *per_point, ""]
    head, rows = display_rows(df, res.swept, mlrl, window)
    md += ["### Statistics at each point", "", markdown_table(head, rows), "", *definitions(res), ""]
    by_claim: dict[str, list[tuple[str, cl.Verdict]]] = {}   # claim -> [(point label, verdict)]
    rows = []
    for point in res.success:
        verdicts = cl.capture_claims(res, point, mlrl) + cl.dominance_claims(res, point, mlrl)
        for v in verdicts:
            by_claim.setdefault(v.claim, []).append((_values(res, point), v))
            rows.append([point_label(res, point), v.claim, f"**{v.verdict}**", v.evidence])
    difficulty = cl.difficulty_claim(res)
    md += ["### How hard the task is against σ²", "", _verdict_table(difficulty), "",
           "### The paper's claims at each point", "",
           markdown_table(["point", "claim", "verdict", "evidence (mean [95% CI] over seeds)"],
                          rows), ""]
    for v in difficulty:
        by_claim.setdefault(v.claim, []).append(("", v))
    return md, by_claim


def guiding_section(res: Results | None, why: str, fig_dir: Path, md_dir: Path
                    ) -> tuple[list[str], dict[tuple[str, str], cl.Verdict]]:
    """Fig. 8, the statistics per learner and the 4.2 claim; one sentence if not run."""
    md = [f"## {GUIDING_HEADING}", ""]
    if res is None:
        return md + [why, ""], {}
    mlrl = mlrl_learner(res)
    drawn = _redraw(res, fig_dir)
    df = guiding_summary(res)
    window = summary_window(res)
    verdicts = cl.guiding_claims(res, mlrl)
    head, rows = guiding_rows(df, window, mlrl)
    md += [guiding_setup(res), "", *guiding_observations(res, df), "",
           *_figures_md(drawn, fig_dir, md_dir, ["success_rate"]),
           *[f"*{n}*" for n in res.notes], "", "### Statistics", "", markdown_table(head, rows),
           "", *definitions(res), *guiding_definitions(res), "",
           f"### The paper's claim: {cl.GUIDING_CLAIM}", "",
           _verdict_table(list(verdicts.values())), "", *_guiding_conclusion(res, verdicts), ""]
    return md, verdicts


def _guiding_conclusion(res: Results, verdicts: dict[tuple[str, str], cl.Verdict]
                        ) -> list[str]:
    """The claim as a whole, per SARSA: it holds only where every comparison is supported."""
    found = {v.verdict for v in verdicts.values()}
    if found == {cl.UNTESTABLE}:
        return ["There are too few successes to compare the learners: these results can neither "
                "support nor contradict the claim."]
    parts = []
    for other in dict.fromkeys(o for o, _ in verdicts):
        by = {}
        for (o, m), v in verdicts.items():
            if o == other:
                by.setdefault(v.verdict, []).append(
                    f"over the last {summary_window(res):,} trials" if m == "last"
                    else "over all trials")
        parts.append(f"against {display_name(other)} it is "
                     + " and ".join(f"{k} {' and '.join(ms)}" for k, ms in by.items()))
    whole = ("holds on these results" if found == {cl.SUPPORTED} else
             "does not hold on these results: a SARSA is shown above MLRL"
             if cl.CONTRADICTED in found else "is not shown on these results")
    seeds, trials = res.budget(())
    rising = [display_name(n) for n in still_rising(res)]
    budget = (f"These verdicts are for {seeds} seeds × {trials:,} trials (the paper's text gives "
              "no number of trials or seeds for Fig. 8)"
              + (f"; {' and '.join(rising)} {'was' if len(rising) == 1 else 'were'} still rising "
                 "at the end, so a longer run could change them." if rising else "."))
    return [f"In all, the claim {whole}; " + "; ".join(parts) + ".", "", budget]


def _guiding_glance(res: Results | None, verdicts: dict[tuple[str, str], cl.Verdict]
                    ) -> list[str]:
    if res is None:
        return []
    others = list(dict.fromkeys(o for o, _ in verdicts))
    rows = [[cl.guiding_measure(res, m)] + [verdicts[(o, m)].verdict for o in others]
            for m in cl.GUIDING_MEASURES]
    return [f"The guiding task (`{res.folder}`): {cl.GUIDING_CLAIM}", "",
            markdown_table(["measure"] + [f"vs {display_name(o)}" for o in others], rows), ""]


def _values(res: Results, point) -> str:
    return ", ".join(fmt_value(v) for v in point)


def _overview(exps: dict[str, list[cl.Verdict]],
              sweep: dict[str, list[tuple[str, cl.Verdict]]], names: dict[str, str],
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


def build_report(paper: Path, sigma015: Path, sweep: Path, out: Path, console=None,
                 guiding: Path | None = None) -> Path:
    """Write the report `out` and its figures into figures/ beside it; return `out`. Without
    guiding results (None, or a folder without trials) the guiding section is one sentence."""
    results = {"paper": require(paper, "paper"), "sigma015": require(sigma015, "sigma015"),
               "sweep": require(sweep, "sweep")}
    guide, why = guiding_results(guiding)
    out = Path(out)
    md_dir = out.parent
    fig_root = md_dir / "figures"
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
            console.print(f"report: {res.folder}", highlight=False)
        md, verdicts[key] = experiment_section(res, headings[key],
                                               fig_root / str(res.config.get("name", key)), md_dir)
        sections += md
    if console:
        console.print(f"report: {results['sweep'].folder}", highlight=False)
    sweep_md, sweep_verdicts = sweep_section(
        results["sweep"], fig_root / str(results["sweep"].config.get("name", "sweep")), md_dir)
    if console and guide is not None:
        console.print(f"report: {guide.folder}", highlight=False)
    guiding_md, guiding_verdicts = guiding_section(
        guide, why, fig_root / str(guide.config.get("name", "guiding") if guide else ""), md_dir)
    rebuild_guiding = f" --guiding {guiding}" if guiding is not None else ""
    head = [
        "# Reproduction of “Decoupling MDPs Step by Step from a POMDP”: the capture and guiding "
        "tasks",
        "",
        f"Generated by `{REPORT_COMMAND}` from the results folders below; every number, figure "
        "and verdict is computed from them (do not edit by hand). Rebuild with "
        f"`{REPORT_COMMAND} --paper {results['paper'].folder} --sigma015 "
        f"{results['sigma015'].folder} --sweep {results['sweep'].folder}{rebuild_guiding} "
        f"--out {out}`.",
        "",
        "How a claim is judged: **supported** when the bootstrap interval (95 %, over seeds) of "
        "the difference it needs lies on its side of 0; **contradicted** when it lies on the "
        "other side; **not supported** when it holds 0 (the data cannot tell); **not testable** "
        "when the results lack what the claim needs. A bound (SARSA1 ≤ Reference 1) is "
        "supported unless the learner is shown above it. A cell never updated has D₁ = 1 "
        "(spec), so a cell at D₁ = 1 in every seed may be one the agent never reached: a "
        f"region where more than {cl.UNTOUCHED_MAX:.0%} of the cells are so is not testable. "
        "There is no correction for the number of checks: of the dozens of verdicts below, one "
        "whose interval barely excludes 0 could flip with other seeds. In the guiding task, "
        f"where successes can be rare, a comparison with fewer than {cl.MIN_SUCCESSES} successes "
        "in the compared trials of both learners together is not testable: a bootstrap over a "
        "handful of seeds is too narrow for so few events.",
        "",
        "## The claims at a glance",
        "",
        *_overview(verdicts, sweep_verdicts, short,
                   ", ".join(short_name(k) for k in results["sweep"].swept)),
        *_guiding_glance(guide, guiding_verdicts),
    ]
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(head + sections + sweep_md + guiding_md).rstrip() + "\n")
    return out
