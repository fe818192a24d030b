"""The guiding task's part of the reproduction report (paper 3.2, 4.2, Fig. 8): what was run,
Fig. 8, the statistics table per learner, plain statements of how often the robot succeeded,
and the paper's claim judged."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from mlrl_cli.errors import ResultsError
from mlrl_cli.plots import stats as st
from mlrl_cli.plots.names import display_name, in_words
from mlrl_cli.plots.load import (Results, mlrl_learner, read_eval_scores, read_results,
                                 trial_runs, with_references)
from mlrl_cli.plots.runs import Runs
from mlrl_cli.plots.tables import (REPORT_COMMAND, definitions, figures_md, fmt_ci,
                                   learner_summary, markdown_table, summary_window)
from mlrl_cli.plots.verdicts import judge, verdict_table
from mlrl_cli.results import has_results
from mlrl_cli.tasks.guiding import claims as cl
from mlrl_cli.tasks.guiding.config import PREDICTOR, RATE, REPORT_INPUTS
from mlrl_cli.tasks.guiding.lengths import length_rows, lengths_markdown, success_matrices
from mlrl_cli.tasks.kind import ReportInput, ReportPart

GUIDING_HEADING = "The guiding task (paper 4.2, Fig. 8)"
JUDGING = ("In the guiding task, where successes can be rare, a comparison with fewer than "
           f"{cl.MIN_SUCCESSES} successes in the compared trials of both learners together is "
           "not testable: a bootstrap over a handful of seeds is too narrow for so few events.")

# Learning parameters as the paper writes them, by their config field.
PARAMETERS = {"step_size": "α", "epsilon": "ε", "gamma": "γ", "bias": "b"}


def _mesh(inputs: dict) -> str:
    bins = [int(v) for v in inputs.values() if isinstance(v, int)]
    cells = int(np.prod(bins)) if bins else 0
    return " × ".join(f"{k} {v}" for k, v in inputs.items()) + f" = {cells:,} cells"


def _layers(res: Results, name: str) -> str:
    layers = [layer.get("inputs") for layer in res.layers(name)]
    parts = [f"({_mesh(x)})" for x in layers if isinstance(x, dict)]
    if not parts:
        return f"{display_name(name)}: no layers in config.yaml"
    label = "layer" if len(parts) == 1 else "layers"
    return f"{display_name(name)}: {label} " + ", then ".join(parts)


def _parameters(res: Results, names: list[str]) -> str:
    """The learning parameters, once if every learner shares them."""
    def of(name: str) -> str:
        spec = _spec(res, name)
        layer = (res.layers(name) or [{}])[0]
        values = {k: layer.get(k, spec.get(k)) for k in PARAMETERS}
        return ", ".join(f"{PARAMETERS[k]} = {v:g}" for k, v in values.items()
                         if isinstance(v, (int, float)))
    texts = {n: of(n) for n in names}
    if len(set(texts.values())) == 1:
        return f"every learner {next(iter(texts.values()))}"
    return "; ".join(f"{display_name(n)} {t}" for n, t in texts.items())


def guiding_setup(res: Results) -> str:
    """What was run, from config.yaml: budget, time limit, learners and the predictor."""
    seeds, trials = res.budget(())
    names = res.learner_names()
    refs = [n for n in names if n in res.references()]
    learners = [n for n in names if n not in refs]
    limit = res.task.get("time_limit")
    limit_text = (f"; a trial ends at success or after {float(limit):g} s of simulated time"
                  if isinstance(limit, (int, float)) else "")
    lengths = {n: res.runs[()][n].n_trials for n in learners if n in res.runs[()]}
    if len(set(lengths.values())) > 1:    # some learners continued apart
        length_text = "trials by learner: " + ", ".join(
            f"{display_name(n)} {k:,}" for n, k in lengths.items())
    else:
        length_text = f"{trials:,} trials per learner"
    text = (f"Results `{res.folder}` (config `{res.config.get('name')}`): {seeds} seeds × "
            f"{length_text}{limit_text}. Learners (inputs and their bins; image "
            "quantities have one bin for 'not detected'): "
            + "; ".join(_layers(res, n) for n in learners)
            + f"; {_parameters(res, learners)} (γ per second, eq. 14).")
    pred = res.config.get("predictor")
    if isinstance(pred, dict) and isinstance(pred.get("inputs"), dict):
        t = pred.get("training_time")
        trained = (f", trained on {float(t):,.0f} s ({float(t) / 3600:.3g} h) of simulated "
                   "random primitives" if isinstance(t, (int, float)) else "")
        prims = pred.get("training_primitives")
        if isinstance(prims, list) and prims:
            trained += " " + ", ".join(f"A{p}" for p in prims)
        near = pred.get("stay_within")
        if isinstance(near, (int, float)):
            trained += (f", the guiding robot closing in (A1) whenever its estimate of the guided robot is farther "
                        f"than {float(near):g} m and searching (A5) whenever it is not seen")
        text += (f" The predictor of the guided robot's velocity ('predicted'): a mesh over "
                 f"{_mesh(pred['inputs'])}{trained}.")
        text += " " + predictor_fit_text(res)
    if refs:
        what = {"oracle": "herds by the simulator's true poses, which no learner sees: the upper "
                          "bound of what the primitives allow, as far as a hand-made controller "
                          "finds it",
                "random": "takes uniformly random primitives: the floor"}
        text += " References (dotted in Fig. 8): " + "; ".join(
            f"{display_name(n)} {what.get(_spec(res, n).get('target'), 'a fixed controller')}"
            for n in refs) + "."
    return text


def _spec(res: Results, name: str) -> dict:
    spec = res.config.get("learners", {}).get(name, {})
    return spec if isinstance(spec, dict) else {}


def read_predictor_fit(folder: Path) -> dict | None:
    """predictor.json (the predictor's fit, written by mlrl train), None if absent."""
    path = Path(folder) / PREDICTOR
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text())
    except (json.JSONDecodeError, OSError):
        raise ResultsError(f"{path}: corrupt (not JSON)") from None
    if not isinstance(data, dict):
        raise ResultsError(f"{path}: expected a mapping")
    return data


def predictor_fit_text(res: Results) -> str:
    """The predictor's fit as predictor.json states it (held out, a fraction of the variance)."""
    fit = read_predictor_fit(res.folder)
    if fit is None or "points" in fit:
        return "Its fit is not recorded in this folder (no predictor.json)."
    ev, n = fit.get("explained_variance"), fit.get("samples")
    if not isinstance(ev, (int, float)) or not isinstance(n, int):
        return "Its fit in predictor.json lacks explained_variance or samples."
    visited = (f", {fit['cells_visited']:,} of its {fit['cells']:,} cells visited"
               if isinstance(fit.get("cells_visited"), int) and isinstance(fit.get("cells"), int)
               else "")
    held = fit.get("holdout")
    held = f"the last {float(held):.0%} of" if isinstance(held, (int, float)) else "held-out"
    return (f"Trained on {n:,} samples{visited}, it explains {float(ev):.1%} of the variance of "
            f"{held} the samples, held out from its fit (predictor.json); its target is "
            f"{fit.get('target', 'the guided robot velocity')}.")


def guiding_summary(res: Results, settings: st.BootstrapSettings = st.BOOTSTRAP) -> pd.DataFrame:
    """The capture table's columns (first, last, auc, P(MLRL > learner)) plus the successes
    counted, the seeds with one, and the mean simulated duration of a trial [s]."""
    runs = {n: res.runs[()][n] for n in res.learner_names()}
    df = learner_summary(runs, mlrl_learner(res), settings)
    duration = trial_runs(res, "duration")[()]
    extra = []
    for name, r in runs.items():
        d, lo, hi = st.estimate((duration[name].mean,), st.mean, settings)
        wins = int(r.successes.sum())
        extra.append({"successes": wins, "trials_run": r.size,
                      "seeds_with_success": int((r.successes > 0).sum()),
                      "most_in_one_seed": int(r.successes.max()),
                      "duration": d, "duration_lo": lo, "duration_hi": hi,
                      "success_duration": (float(duration[name].on_success.sum() / wins) if wins
                                           else np.nan)})
    return pd.concat([df, pd.DataFrame(extra)], axis=1)


def guiding_rows(df: pd.DataFrame, window: int, mlrl: str | None
                 ) -> tuple[list[str], list[list[str]]]:
    head = ["learner", "seeds", f"first {window:,}", f"last {window:,}", "auc", "successes",
            "mean duration [s]", "time to success [s]"]
    if mlrl:
        head.append(f"P({mlrl} > learner)")
    rows = []
    for r in df.to_dict("records"):
        row = [r["learner"], str(r["seeds"])]
        row += [fmt_ci(r[k], r[f"{k}_lo"], r[f"{k}_hi"]) for k in ("first", "last", "auc")]
        row += [f"{r['successes']:,} of {r['trials_run']:,} ({r['seeds_with_success']} seeds)",
                fmt_ci(r["duration"], r["duration_lo"], r["duration_hi"], 1),
                f"{r['success_duration']:.1f}" if np.isfinite(r["success_duration"]) else "–"]
        if mlrl:
            row.append(fmt_ci(r["p_mlrl_better"], r["p_lo"], r["p_hi"], 2))
        rows.append(row)
    return head, rows


def guiding_definitions(res: Results) -> list[str]:
    return [
        "- successes: trials that ended in success, of all trials of all seeds (in how many "
        "seeds at least one).",
        "- mean duration: the simulated time of a trial [s], averaged over a seed's trials, then "
        "over seeds; a trial that fails runs to the time limit.",
        "- time to success: the simulated time of the trials that succeeded [s], averaged over "
        "all of them (– if none).",
    ]


def _trend(runs: Runs, window: int) -> str:
    """From the first to the last window, with the per-seed change's interval."""
    first, last = runs.first, runs.last
    d = st.estimate((last - first,), st.mean)
    word = {1: "a rise", -1: "a fall", 0: "within noise"}[st.interval_sign(d[1], d[2])]
    text = (f"its rate went from {first.mean():.3f} over the first {window:,} trials to "
            f"{last.mean():.3f} over the last {window:,}, {word} (change per seed {fmt_ci(*d)})")
    trend = st.trend_estimate(runs.trend)
    if trend is not None:
        span, e = trend
        text += (f"; over the last {span:,} trials it changed by {fmt_ci(*e)} per {window:,} "
                 f"trials: {st.TREND[st.interval_sign(e[1], e[2])]}")
    return text


def still_rising(res: Results) -> list[str]:
    """The learners whose rate is shown rising over the last half of the run."""
    refs = set(res.references())
    return [n for n in res.learner_names()
            if n not in refs and (t := st.trend_estimate(res.runs[()][n].trend)) is not None
            and st.interval_sign(t[1][1], t[1][2]) > 0]


def _oracle(res: Results | None, df: pd.DataFrame | None, measure: str
            ) -> tuple[str | None, float | None]:
    """The oracle reference of `res` and its rate (`measure` of df), if it has one."""
    if res is None:
        return None, None
    oracle = next((n for n in res.references() if _spec(res, n).get("target") == "oracle"),
                  None)
    return oracle, (float(df.loc[df["learner"] == oracle, measure].iloc[0]) if oracle else None)


def guiding_observations(res: Results, df: pd.DataFrame, references: Results | None = None,
                         refs_df: pd.DataFrame | None = None) -> list[str]:
    """How often each learner succeeded, and where; plainly, with the numbers. The oracle's
    rate, the ceiling, is its late rate in `res`, or its rate over all its trials in the
    references' own run."""
    window = summary_window(res)
    seeds, _ = res.budget(())
    refs = set(res.references())
    oracle, ceiling = _oracle(res, df, "last")
    if oracle is None:
        oracle, ceiling = _oracle(references, refs_df, "auc")
    out = []
    for r in df.to_dict("records"):
        name = display_name(r["learner"])
        if r["successes"] == 0:
            out.append(f"- {name} never succeeded: 0 of {r['trials_run']:,} trials.")
            continue
        took = (f"; a success took {r['success_duration']:.0f} s on average"
                if np.isfinite(r["success_duration"]) else "")
        of_oracle = (f"; over the last {window:,} trials {r['last'] / ceiling:.0%} of "
                     f"{display_name(oracle)}'s rate" if ceiling and r["learner"] not in refs
                     else "")
        out.append(f"- {name} succeeded in {r['successes']:,} of {r['trials_run']:,} trials "
                   f"({r['successes'] / r['trials_run']:.1%}), in {r['seeds_with_success']} of "
                   f"{r['seeds']} seeds, at most {r['most_in_one_seed']:,} in one seed; "
                   f"{_trend(res.runs[()][r['learner']], window)}{took}{of_oracle}.")
    learners = df[~df["learner"].isin(refs)]
    total, trials = int(learners["successes"].sum()), int(learners["trials_run"].sum())
    rate = total / trials if trials else 0.0
    if total == 0:
        out.append("- No learner succeeded in any trial: the results cannot compare the "
                   "learners' success rates at all.")
    elif rate < 0.1:
        out.append(f"- Success is rare: {total:,} of {trials:,} trials ({rate:.1%}) of all "
                   f"learners. One success moves a seed's rate over {window:,} trials by "
                   f"{1 / window:.3f} and the mean over {seeds} seeds by {1 / window / seeds:.4f}: "
                   "a difference of a few successes is noise, and each comparison below says "
                   "how many successes it rests on.")
    return out


def guiding_results(folder: Path | None, given: ReportInput = REPORT_INPUTS[0]
                    ) -> tuple[Results | None, str]:
    """The guiding results of a report input (the paper's experiment by default), or None and
    the one sentence that says what produces them: the report is whole without them (the
    capture folders, by contrast, are required)."""
    make = f"`{given.producer}` produces them (then rerun `{REPORT_COMMAND}`)"
    if folder is None:
        return None, f"No guiding results were given ({given.flag} FOLDER); {make}."
    folder = Path(folder)
    if not folder.is_dir():
        return None, f"No guiding results in `{folder}`: {make}."
    if not has_results(folder):
        return None, (f"`{folder}` holds no guiding trials yet (a run in progress, or not "
                      f"started): {make}.")
    res = read_results(folder)
    if res.kind != "guiding" or res.swept:
        raise ResultsError(f"{folder}: not the results of one guiding experiment (task.kind "
                           f"{res.kind!r}{', a sweep' if res.swept else ''}); produce them with "
                           f"`{given.producer}` (or pass {given.flag} FOLDER)")
    return res, ""


def guiding_section(res: Results | None, why: str, drawn, md_dir: Path,
                    references: tuple[Results | None, str] = (None, ""),
                    heading: str = GUIDING_HEADING, level: int = 2
                    ) -> tuple[list[str], dict[tuple[str, str], cl.Verdict]]:
    """Fig. 8, the statistics per learner, the references' own run, the 4.2 claim and the
    claim at every length the run reached; one sentence if not run. `drawn`: the figures of
    `res`; `level`: the heading's (its parts one below). The claim compares MLRL with each
    SARSA the results hold (with both, or with neither, as the paper's run has)."""
    h = "#" * level
    md = [f"{h} {heading}", ""]
    if res is None:
        return md + [why, ""], {}
    refs, refs_why = references
    refs_df = guiding_summary(refs) if refs is not None else None
    mlrl = mlrl_learner(res)
    df = guiding_summary(res)
    window = summary_window(res)
    sarsas = tuple(n for n in ("sarsa1", "sarsa2") if n in res.learner_names())
    verdicts = cl.guiding_claims(res, mlrl, sarsas or ("sarsa1", "sarsa2"))
    head, rows = guiding_rows(df, window, mlrl)
    learners = [n for n in res.learner_names() if n not in res.references()]
    lengths = length_rows(success_matrices(res.folder, learners), window, mlrl or "mlrl", sarsas)
    md += [guiding_setup(res), "", *guiding_observations(res, df, refs, refs_df), "",
           *figures_md(drawn, md_dir, ["success_rate"]),
           *[f"*{n}*" for n in res.notes], "", f"{h}# Statistics", "",
           markdown_table(head, rows), "", *definitions(res, RATE), *guiding_definitions(res),
           "", *references_section(refs, refs_why, refs_df, h),
           f"{h}# The paper's claim: {cl.GUIDING_CLAIM}", "",
           verdict_table(list(verdicts.values())), "", *_guiding_conclusion(res, verdicts), "",
           f"{h}# The claim at every length the run reached", "",
           *lengths_markdown(lengths, window, mlrl or "mlrl"),
           *online_and_greedy(res, refs, window, h),
           *trained_films(res, md_dir, h)]
    return md, verdicts


def online_and_greedy(res: Results, refs: Results | None, window: int, h: str) -> list[str]:
    """Each learner's online rate at the end of the run beside its greedy one (`mlrl eval`,
    epsilon 0) of the same seeds, and their difference seed by seed; a reference's rate over
    all its trials beside its own (the references' folder's, or the run's). A learner whose
    evaluation is of another length of the run, or of seeds it lacks, is named and left out.
    [] if neither folder was evaluated greedily."""
    rows, left_out, greedy_rates, shown = [], [], {}, set()
    for run in (r for r in (res, refs) if r is not None):
        read = read_eval_scores(run.folder)
        greedy_of = _greedy_by_learner(read[0]) if read is not None else {}
        for name in (n for n in run.learner_names() if n in greedy_of and n not in shown):
            seeds, greedy, trained = greedy_of[name]
            runs = run.runs[()][name]
            learns = name not in run.references()
            if not np.isin(seeds, runs.seeds).all():
                left_out.append(f"{display_name(name)} (evaluated on seeds its run lacks)")
                continue
            if learns and trained != (runs.n_trials,):
                left_out.append(f"{display_name(name)} (evaluated after "
                                f"{in_words([f'{t:,}' for t in trained])} trials, its run has "
                                f"{runs.n_trials:,}: `mlrl eval` it again)")
                continue
            shown.add(name)
            online = (runs.last if learns else runs.mean)[np.searchsorted(runs.seeds, seeds)]
            if run is res and learns:
                greedy_rates[name] = greedy
            rows.append([display_name(name), str(len(seeds)),
                         f"{runs.n_trials:,}" if learns else "– (a reference)",
                         fmt_ci(*st.estimate((online,), st.mean)) + ("" if learns else " (all)"),
                         fmt_ci(*st.estimate((greedy,), st.mean)),
                         fmt_ci(*st.estimate((greedy - online,), st.mean))])
    if not rows and not left_out:
        return []
    mlrl = mlrl_learner(res)
    compared = [f"{display_name(mlrl)} − {display_name(o)} {fmt_ci(*d)} ({judge(*d[1:])})"
                for o in ("sarsa1", "sarsa2") if mlrl in greedy_rates and o in greedy_rates
                for d in [st.estimate((greedy_rates[mlrl], greedy_rates[o]), st.mean_difference)]]
    return [f"{h}# Online and greedy at the end", "",
            *([markdown_table(["learner", "seeds", "trials trained",
                               f"online, last {window:,} trials", "greedy (`mlrl eval`, ε = 0)",
                               "greedy − online"], rows), ""] if rows else []),
            f"Online: each seed's rate over the last {window:,} trials of the run, exploring "
            "and learning (a reference's: over all its trials, marked 'all'); greedy: the same "
            "seed's agent run by `mlrl eval` on fresh trials, learning off, no exploration (the "
            "evaluation sections below give its trials); greedy − online: the difference seed "
            "by seed, over the seeds evaluated. Mean over seeds [95% bootstrap CI]."
            + (f" The greedy rates compared as the claim's verdict compares the online ones: "
               f"{'; '.join(compared)}." if compared else "")
            + (f" Not shown: {in_words(left_out)}." if left_out else ""), ""]


def _greedy_by_learner(scores: list) -> dict[str, tuple[np.ndarray, np.ndarray, tuple]]:
    """Per learner: the seeds (ascending), their greedy (epsilon 0) success rates and the
    trials their agents had trained (each length found, ascending), from read_eval_scores'
    per-unit scores."""
    out: dict[str, list] = {}
    for s in scores:
        if float(s["epsilon"]) == 0.0:
            out.setdefault(s["learner"], []).append(s)
    merged = {}
    for name, units in out.items():
        seeds, scores = st.merged_seed_scores(units, ("success",))
        merged[name] = (seeds, scores["success"], tuple(sorted({int(u["trained"]) for u in units})))
    return merged


FILM = "{learner}-trained-seed{seed}.gif"
"""A trained agent's film beside the run's figures, as `mlrl render --agent` writes it."""


def trained(res: Results, learner: str) -> int:
    """The trials a learner of the run was trained to (its own, if learners differ)."""
    runs = res.runs[()]
    return runs[learner].n_trials if learner in runs else res.budget(())[1]


def trained_films(res: Results, md_dir: Path, h: str) -> list[str]:
    """Links to the films of trained agents of this run found beside its figures, each with
    the command that makes it (they are made by hand: an episode takes minutes to draw)."""
    name = str(res.config.get("name", "guiding"))
    films = sorted((md_dir / "figures" / name).glob(FILM.format(learner="*", seed="*")))
    if not films:
        return []
    md = [f"{h}# A trained agent to watch", ""]
    for film in films:
        learner, _, seed = film.stem.partition("-trained-seed")
        md += [f"[{display_name(learner)}, seed {seed}, greedy]({film.relative_to(md_dir).as_posix()}): "
               f"`mlrl render --agent {res.folder} --learner {learner} --seed {seed} --every 3 "
               f"--scale 0.5 --out {film.relative_to(md_dir.parent).as_posix()}`: the episode "
               f"of seed {seed} (`env.reset(seed={seed})`) with the tables the agent had after "
               f"its {trained(res, learner):,} trials, learning off (one frame in three, at half "
               "size; without `--every` and `--scale`, at full length).", ""]
    return md


def references_section(refs: Results | None, why: str, df: pd.DataFrame | None, h: str
                       ) -> list[str]:
    """The references' own run (they do not learn: their rate is the same at any length, so
    it is run once, apart from the learners'; Fig. 8 draws their levels, marked 'own run')."""
    md = [f"{h}# The references, run apart", ""]
    if refs is None:
        return md + [why, ""]
    seeds, trials = refs.budget(())
    what = {"oracle": "herds by the simulator's true poses, which no learner sees: the upper "
                      "bound of what the primitives allow, as far as a hand-made controller "
                      "finds it", "random": "takes uniformly random primitives: the floor"}
    rows = [[display_name(r["learner"]), str(r["seeds"]), fmt_ci(r["auc"], r["auc_lo"], r["auc_hi"]),
             f"{r['successes']:,} of {r['trials_run']:,}",
             fmt_ci(r["duration"], r["duration_lo"], r["duration_hi"], 1),
             f"{r['success_duration']:.1f}" if np.isfinite(r["success_duration"]) else "–"]
            for r in df.to_dict("records")]
    return md + [
        f"Results `{refs.folder}` (config `{refs.config.get('name')}`): {seeds} seeds × "
        f"{trials:,} trials each, in the same world; they do not learn, so their rate does not "
        "change with more trials, and the paper run, continued, does not run them again. "
        + "; ".join(f"{display_name(n)} {what.get(_spec(refs, n).get('target'), 'a fixed controller')}"
                    for n in refs.learner_names()) + ". Fig. 8 draws their rates as dotted levels, marked "
        "'own run'.", "",
        markdown_table(["reference", "seeds", f"{RATE}, all trials", "successes",
                        "mean duration [s]", "time to success [s]"], rows), ""]


MEASURE_WORDS = {"last": "over the last {window:,} trials",
                 "auc": "over all trials",
                 "last_shared": "over the last {window:,} of the {shared:,} trials both have",
                 "auc_shared": "over the {shared:,} trials both have"}


def _shared(res: Results, other: str) -> int:
    """The trials MLRL and `other` both have (the shorter's length)."""
    runs = res.runs[()]
    mlrl = mlrl_learner(res) or "mlrl"
    return min(runs[n].n_trials for n in (mlrl, other) if n in runs)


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
                words = ("over the last {window:,} trials of each, each at its own end"
                         if m == "last" and (o, "last_shared") in verdicts else MEASURE_WORDS[m])
                by.setdefault(v.verdict, []).append(words.format(
                    window=summary_window(res), shared=_shared(res, o)))
        parts.append(f"against {display_name(other)} it is "
                     + " and ".join(f"{k} {' and '.join(ms)}" for k, ms in by.items()))
    whole = ("holds on these results" if found == {cl.SUPPORTED} else
             "does not hold on these results: a SARSA is shown above MLRL"
             if cl.CONTRADICTED in found else "is not shown on these results")
    seeds, trials = res.budget(())
    rising = [display_name(n) for n in still_rising(res)]
    lengths = {n: r.n_trials for n, r in res.runs[()].items() if n not in res.references()}
    if len(set(lengths.values())) > 1:
        trials = min(lengths.values())
        apart = in_words([f"{display_name(n)} {k:,}" for n, k in lengths.items() if k != trials])
        length_words = f"{trials:,} trials ({apart})"
    else:
        length_words = f"{trials:,} trials"
    budget = (f"These verdicts are for {seeds} seeds × {length_words} (the paper's text gives "
              "no number of trials or seeds for Fig. 8)"
              + (f"; {in_words(rising)} {'was' if len(rising) == 1 else 'were'} still rising "
                 "at the end, so a longer run could change them." if rising else "."))
    return [f"In all, the claim {whole}; " + "; ".join(parts) + ".", "", budget]


def _guiding_glance(res: Results | None, verdicts: dict[tuple[str, str], cl.Verdict]
                    ) -> list[str]:
    if res is None:
        return []
    others = list(dict.fromkeys(o for o, _ in verdicts))
    measures = list(dict.fromkeys(m for _, m in verdicts))
    runs = res.runs[()]
    lengths = {r.n_trials for r in runs.values()}
    shared = min(lengths) if len(lengths) > 1 else None
    rows = [[cl.guiding_measure(res, m, shared) if m != "last" or any(
                (o, "last_shared") in verdicts for o in others) else cl.guiding_measure(res, m)]
            + [verdicts[(o, m)].verdict if (o, m) in verdicts else "–" for o in others]
            for m in measures]
    return [f"The guiding task (`{res.folder}`): {cl.GUIDING_CLAIM}", "",
            markdown_table(["measure"] + [f"vs {display_name(o)}" for o in others], rows), ""]


def _drawn(res: Results | None, fig_root: Path, draw, console):
    if res is None:
        return None
    if console:
        console.print(f"report: {res.folder}", highlight=False, markup=False)
    return draw(res, fig_root / str(res.config.get("name", "guiding")))


def report(loaded: tuple[tuple[Results | None, str], tuple[Results | None, str]],
           fig_root: Path, md_dir: Path, draw, console=None) -> ReportPart:
    """The paper's experiment, with the references' own run beside its learners."""
    (res, why), references = loaded
    if res is not None and references[0] is not None and references[0].references():
        res = with_references(res, references[0], "--guiding-references")  # Fig. 8's levels
    md, verdicts = guiding_section(res, why, _drawn(res, fig_root, draw, console), md_dir,
                                   references)
    return ReportPart(JUDGING, _guiding_glance(res, verdicts), md)
