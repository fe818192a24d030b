"""The guiding task in `mlrl report` (paper 4.2, Fig. 8): the claim judged on synthetic results
whose answer is known, the statistics and Fig. 8 checked against independent computations, and
the section present with the results and one sentence without them."""
from __future__ import annotations

import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from typer.testing import CliRunner

from mlrl_cli.analysis.load import load_results
from mlrl_cli.analysis.report import build_report, redraw
from mlrl_cli.plots import stats as st
from mlrl_cli.tasks.guiding import claims as cl
from mlrl_cli.tasks.guiding import figures as fg
from mlrl_cli.plots.tables import fmt_ci
from mlrl_cli.tasks.guiding.report import (guiding_results, guiding_section, guiding_summary,
                                           still_rising)
from mlrl_cli.errors import ResultsError
from tests.test_plots import write_parts
from tests.test_report import contrary, paper_like, report_app, sweep

# its module-scoped runs are made once: the module's tests run on one pytest-xdist worker
pytestmark = pytest.mark.xdist_group("test_report_guiding")

SEEDS, TRIALS, WINDOW, TIME_LIMIT = 10, 200, 50, 300.0
COARSE = {"guided_u": 5, "cage_u": 5}
FINE = {**COARSE, "guided_cos": 3, "guided_sin": 3, "predicted": 3}
PARAMS = {"kind": "td", "target": "sarsa", "epsilon": 0.05, "gamma": 0.95, "bias": 0.007}
LEARNERS = {
    "sarsa1": {**PARAMS, "layers": [{"inputs": COARSE, "weight": 1.0, "step_size": 0.08}]},
    "sarsa2": {**PARAMS, "layers": [{"inputs": FINE, "weight": 1.0, "step_size": 0.08}]},
    "mlrl": {**PARAMS, "layers": [{"inputs": COARSE, "weight": 1.0, "step_size": 0.08},
                                  {"inputs": FINE, "weight": 1.0, "step_size": 0.08}]},
}
CLAIMS = [(o, m) for o in ("sarsa1", "sarsa2") for m in ("last", "auc")]


def guiding_config(name="guiding-paper"):
    return {"name": name, "task": {"kind": "guiding", "time_limit": TIME_LIMIT},
            "learners": LEARNERS, "seeds": SEEDS, "trials": TRIALS, "summary_window": WINDOW,
            "predictor": {"inputs": {"guided_u": 6, "guided_cos": 5, "guided_sin": 5,
                                     "cage_u": 4},
                          "training_time": 36000.0, "training_primitives": [0, 1, 2, 3, 4]}}


def durations(success: np.ndarray, seed: int) -> np.ndarray:
    """A success takes 20 ... 280 s, a failure runs to the time limit (with a primitive's
    overshoot of up to 4 s)."""
    rng = np.random.default_rng(seed)
    return np.where(success, rng.uniform(20, 280, success.shape),
                    TIME_LIMIT + rng.integers(0, 5, success.shape))


def write_guiding(folder: Path, success: dict[str, np.ndarray]) -> tuple[Path, dict]:
    """A guiding results folder (trials.parquet with duration [s]); returns it and the
    durations written, {learner: [seed, trial]}."""
    folder.mkdir(parents=True)
    (folder / "config.yaml").write_text(yaml.safe_dump(guiding_config(), sort_keys=False))
    frames, dur = [], {}
    for k, (name, arr) in enumerate(success.items()):
        dur[name] = durations(arr, k)
        s, t = np.meshgrid(np.arange(arr.shape[0]), np.arange(arr.shape[1]), indexing="ij")
        frames.append(pd.DataFrame({"learner": name, "seed": s.ravel().astype(np.int64),
                                    "trial": t.ravel().astype(np.int64),
                                    "success": arr.ravel().astype(bool),
                                    "steps": np.full(arr.size, 40, np.int64),
                                    "return": np.where(arr.ravel(), 10.0, 0.1),
                                    "duration": dur[name].ravel()}))
    df = pd.concat(frames, ignore_index=True).sample(frac=1.0, random_state=0)
    write_parts(folder / "trials.parquet", df.reset_index(drop=True), n_parts=3)
    return folder, dur


def rates(r: dict[str, float], seed=0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    return {n: rng.random((SEEDS, TRIALS)) < p for n, p in r.items()}


def read_success(folder: Path) -> dict[str, np.ndarray]:
    """The success [seed, trial] per learner written in a folder, read back whole."""
    df = pd.read_parquet(folder / "trials.parquet").sort_values(["learner", "seed", "trial"])
    return {str(n): g["success"].to_numpy().reshape(g["seed"].nunique(), -1)
            for n, g in df.groupby("learner", observed=True)}


def judged(folder: Path) -> dict[tuple[str, str], str]:
    return {k: v.verdict for k, v in cl.guiding_claims(load_results(folder), "mlrl").items()}


# --- the claim on results with a known answer --------------------------------------------------

def test_mlrl_clearly_better_is_supported_and_clearly_worse_contradicted(tmp_path):
    better, _ = write_guiding(tmp_path / "b", rates({"sarsa1": 0.1, "sarsa2": 0.15, "mlrl": 0.4}))
    assert judged(better) == {k: cl.SUPPORTED for k in CLAIMS}
    worse, _ = write_guiding(tmp_path / "w", rates({"sarsa1": 0.4, "sarsa2": 0.35, "mlrl": 0.1}))
    assert judged(worse) == {k: cl.CONTRADICTED for k in CLAIMS}
    ev = cl.guiding_claims(load_results(better), "mlrl")[("sarsa2", "last")].evidence
    s = read_success(better)
    assert f"MLRL {s['mlrl'][:, -WINDOW:].mean():.3f} [" in ev
    assert f"successes: MLRL {int(s['mlrl'][:, -WINDOW:].sum()):,} of {SEEDS * WINDOW:,}" in ev


def test_all_equal_is_not_supported(tmp_path):
    same = rates({"mlrl": 0.2})["mlrl"]
    folder, _ = write_guiding(tmp_path / "e", {n: same.copy() for n in LEARNERS})
    assert judged(folder) == {k: cl.NOT_SUPPORTED for k in CLAIMS}
    ev = cl.guiding_claims(load_results(folder), "mlrl")[("sarsa1", "auc")].evidence
    # seeds are resampled apart (unpaired), so the interval is around 0, not a point
    d = re.search(r"difference 0\.000 \[(-[0-9.]+), ([0-9.]+)\]", ev)
    assert d and float(d[1]) < 0 < float(d[2]) and "P(MLRL > SARSA1) = 0.50 [" in ev


def test_no_successes_at_all_is_not_testable_and_said_plainly(tmp_path):
    zero = np.zeros((SEEDS, TRIALS), bool)
    folder, _ = write_guiding(tmp_path / "z", {n: zero.copy() for n in LEARNERS})
    assert judged(folder) == {k: cl.UNTESTABLE for k in CLAIMS}
    res, _ = guiding_results(folder)
    md, _ = guiding_section(res, "", redraw(res, tmp_path / "figs"), tmp_path)
    text = "\n".join(md)
    assert "No learner succeeded in any trial" in text
    assert "MLRL never succeeded: 0 of 2,000 trials." in text
    assert "too few successes to compare the learners" in text


def test_a_handful_of_successes_is_not_testable_though_the_bootstrap_excludes_zero(tmp_path):
    """Five seeds of MLRL with one late success each, none for the SARSAs: a percentile bootstrap
    over 10 seeds puts the difference above 0, but 5 successes cannot tell the learners apart."""
    zero = np.zeros((SEEDS, TRIALS), bool)
    mlrl = zero.copy()
    mlrl[:5, -1] = True
    folder, _ = write_guiding(tmp_path / "r", {"sarsa1": zero, "sarsa2": zero.copy(), "mlrl": mlrl})
    res = load_results(folder)
    raw = cl.higher_rate(res, (), "mlrl", "sarsa1", "last", "raw")
    assert raw.verdict == cl.SUPPORTED                      # what the interval alone would say
    v = cl.guiding_claims(res, "mlrl")
    assert {k: x.verdict for k, x in v.items()} == {k: cl.UNTESTABLE for k in CLAIMS}
    assert ("MLRL 5 of 500 trials, SARSA1 0 of 500: fewer than 10 together"
            in v[("sarsa1", "last")].evidence)
    md, _ = guiding_section(res, "", redraw(res, tmp_path / "figs"), tmp_path)
    assert "Success is rare: 5 of 6,000 trials (0.1%)" in "\n".join(md)


# --- the statistics and Fig. 8 against independent computations -------------------------------

def test_statistics_table_matches_independent_numbers(tmp_path):
    success = rates({"sarsa1": 0.1, "sarsa2": 0.2, "mlrl": 0.3}, seed=3)
    folder, dur = write_guiding(tmp_path / "s", success)
    df = guiding_summary(load_results(folder)).set_index("learner")
    for name, arr in success.items():
        row = df.loc[name]
        assert row["first"] == pytest.approx(arr[:, :WINDOW].mean())
        assert row["last"] == pytest.approx(arr[:, -WINDOW:].mean())
        assert row["auc"] == pytest.approx(arr.mean())
        assert row["successes"] == arr.sum() and row["trials_run"] == SEEDS * TRIALS
        assert row["duration"] == pytest.approx(dur[name].mean(axis=1).mean())
        assert row["duration_lo"] < row["duration"] < row["duration_hi"]
        assert row["success_duration"] == pytest.approx(dur[name][arr].mean())
        assert row["last_lo"] <= row["last"] <= row["last_hi"]
    late = {n: a[:, -WINDOW:].mean(axis=1) for n, a in success.items()}
    p = np.mean([[(m > s) + 0.5 * (m == s) for s in late["sarsa1"]] for m in late["mlrl"]])
    assert df.loc["sarsa1", "p_mlrl_better"] == pytest.approx(p)


def test_fig8_plots_the_moving_average_mean_over_seeds_with_a_std_band(tmp_path):
    success = rates({"sarsa1": 0.1, "sarsa2": 0.2, "mlrl": 0.3}, seed=5)
    folder, _ = write_guiding(tmp_path / "f", success)
    drawn = redraw(load_results(folder), tmp_path / "figs")
    fig8 = drawn.figures["success_rate"]
    assert fig8.window == WINDOW and fig8.caption.startswith("Fig. 8. Success rate, 50-trial")
    for name, arr in success.items():
        # independently: pandas' rolling mean per seed, then the mean and std over seeds
        rolled = pd.DataFrame(arr.T.astype(float)).rolling(WINDOW).mean().dropna().to_numpy().T
        x, y = fig8.lines[name]
        np.testing.assert_array_equal(x, np.arange(WINDOW, TRIALS + 1))
        np.testing.assert_allclose(y, rolled.mean(axis=0), atol=1e-12)
        lo, hi = fig8.bands[name]
        np.testing.assert_allclose(hi - y, rolled.std(axis=0, ddof=1), atol=1e-12)
        np.testing.assert_allclose(y - lo, rolled.std(axis=0, ddof=1), atol=1e-12)
    assert (tmp_path / "figs" / "success_rate.png").stat().st_size > 10_000
    # the legend counts the successes: they may be few
    zero = np.zeros((SEEDS, TRIALS), bool)
    one = zero.copy()
    one[0, 7] = True
    folder, _ = write_guiding(tmp_path / "z", {"sarsa1": zero, "sarsa2": one,
                                               "mlrl": success["mlrl"]})
    fig = fg.guiding_success_rate(load_results(folder), (), WINDOW, tmp_path / "z8")
    assert list(fig.labels.values()) == ["SARSA1 (0 successes)", "SARSA2 (1 success)",
                      f"MLRL ({int(success['mlrl'].sum()):,} successes)"]
    np.testing.assert_array_equal(fig.lines["sarsa1"][1], 0.0)


# --- the section in the report ------------------------------------------------------------------

@pytest.fixture(scope="module")
def capture_folders(tmp_path_factory):
    root = tmp_path_factory.mktemp("capture")
    return paper_like(root / "p"), contrary(root / "c"), sweep(root / "s")


def section(md: str, heading: str) -> str:
    return md.split(f"## {heading}")[1].split("\n## ")[0]


def test_the_section_appears_with_the_results_and_is_one_sentence_without(tmp_path,
                                                                           capture_folders):
    # Constant rates; the trend test is a 95% interval, so about 1 in 40 constant runs shows a
    # rise by chance (seed 0's MLRL does): seed 1 is one whose draws show none, checked once.
    guiding, _ = write_guiding(tmp_path / "g", rates({"sarsa1": 0.1, "sarsa2": 0.15, "mlrl": 0.4},
                                                     seed=1))
    folders = dict(zip(("paper", "sigma015", "sweep"), capture_folders), guiding=guiding)
    with_it = build_report(folders, tmp_path / "a" / "reproduction.md").read_text()
    body = section(with_it, "The guiding task (paper 4.2, Fig. 8)")
    links = re.findall(r"\]\((figures/[^)]+)\)", body)
    assert links == ["figures/guiding-paper/success_rate.png"]
    assert (tmp_path / "a" / links[0]).is_file()
    assert "10 seeds × 200 trials per learner; a trial ends at success or after 300 s" in body
    assert "MLRL: layers (guided_u 5 × cage_u 5 = 25 cells), then (guided_u 5 × cage_u 5 × " \
           "guided_cos 3 × guided_sin 3 × predicted 3 = 675 cells)" in body
    assert "trained on 36,000 s (10 h)" in body
    assert "| learner | seeds | first 50 | last 50 | auc | successes | mean duration [s] | " \
           "time to success [s] | P(mlrl > learner) |" in body
    assert "Its fit is not recorded in this folder (no predictor.json)." in body
    assert body.count("| **supported** |") == 4
    assert "In all, the claim holds on these results; against SARSA1 it is supported over the " \
           "last 50 trials and over all trials; against SARSA2" in body
    assert "These verdicts are for 10 seeds × 200 trials (the paper's text gives no number of " \
           "trials or seeds for Fig. 8)." in body            # constant rates: nothing rising
    glance = section(with_it, "The claims at a glance")
    assert cl.GUIDING_CLAIM in glance
    assert "| last 50 trials | supported | supported |" in glance
    assert "| all trials (AUC) | supported | supported |" in glance
    assert f"--guiding {guiding}" in with_it

    # through the command: a missing folder is one sentence, exit 0, the rest unchanged
    out = tmp_path / "b" / "reproduction.md"
    args = ["report", "--paper", str(capture_folders[0]), "--sigma015", str(capture_folders[1]),
            "--sweep", str(capture_folders[2]), "--guiding", str(tmp_path / "absent"),
            "--guiding-references", str(tmp_path / "absent-too"), "--out", str(out)]
    result = CliRunner().invoke(report_app(), args)
    assert result.exit_code == 0, result.output
    without = out.read_text()
    body = section(without, "The guiding task (paper 4.2, Fig. 8)").strip()
    assert body == (f"No guiding results in `{tmp_path / 'absent'}`: `mlrl train "
                    "configs/guiding/paper.yaml` produces them (then rerun `mlrl report`).")
    assert cl.GUIDING_CLAIM not in without and not (tmp_path / "b" / "figures" /
                                                    "guiding-paper").exists()
    capture = lambda md: md[md.index("\n## σ²"):md.index("## The guiding task")]  # noqa: E731
    assert capture(with_it) == capture(without)


def test_references_and_the_predictors_fit_are_stated(tmp_path):
    """With the oracle and random beside the learners: they are described, each learner's late
    rate is given as a fraction of the oracle's, they do not count among the learners'
    successes, and predictor.json's fit is quoted."""
    guiding, dur = write_guiding(tmp_path / "g", rates(
        {"sarsa1": 0.02, "sarsa2": 0.02, "mlrl": 0.04, "oracle": 0.9, "random": 0.0}))
    cfg = yaml.safe_load((guiding / "config.yaml").read_text())
    cfg["learners"] |= {"oracle": {"kind": "reference", "target": "oracle"},
                        "random": {"kind": "reference", "target": "random"}}
    (guiding / "config.yaml").write_text(yaml.safe_dump(cfg, sort_keys=False))
    (guiding / "predictor.json").write_text(
        '{"explained_variance": 0.392, "samples": 26528, "cells": 600, "cells_visited": 167, '
        '"holdout": 0.2, "target": "the measured velocity [m/s]"}')
    res = load_results(guiding)
    md, _ = guiding_section(res, "", redraw(res, tmp_path / "fig"), tmp_path)
    body = "\n".join(md)
    assert "Trained on 26,528 samples, 167 of its 600 cells visited, it explains 39.2% of the " \
           "variance of the last 20% of the samples" in body
    assert "References (dotted in Fig. 8): Oracle herds by the simulator's true poses" in body
    assert "Random takes uniformly random primitives: the floor" in body
    df = guiding_summary(res)
    late = dict(zip(df["learner"], df["last"]))
    assert f"{late['mlrl'] / late['oracle']:.0%} of Oracle's rate" in body
    success = read_success(guiding)
    learners = sum(int(v.sum()) for k, v in success.items() if k in LEARNERS)
    assert f"Success is rare: {learners:,} of {3 * SEEDS * TRIALS:,} trials" in body
    wins = dur["oracle"][success["oracle"]]
    assert f"| {wins.mean():.1f} |" in body                        # time to success


def test_a_folder_without_trials_yet_and_a_wrong_folder(tmp_path):
    running = tmp_path / "running"
    running.mkdir()
    (running / "config.yaml").write_text(yaml.safe_dump(guiding_config()))
    res, why = guiding_results(running)
    assert res is None and "holds no guiding trials yet" in why
    assert "`mlrl train configs/guiding/paper.yaml`" in why
    assert guiding_results(None)[0] is None
    with pytest.raises(ResultsError, match="not the results of one guiding experiment"):
        guiding_results(paper_like(tmp_path / "capture"))


def test_a_learner_still_rising_at_the_end_is_named(tmp_path):
    success = rates({"sarsa1": 0.1, "sarsa2": 0.1, "mlrl": 0.1}, seed=7)
    rng = np.random.default_rng(8)
    success["sarsa1"][:, -WINDOW:] = rng.random((SEEDS, WINDOW)) < 0.5     # a late jump
    folder, _ = write_guiding(tmp_path / "up", success)
    res, _ = guiding_results(folder)
    assert still_rising(res) == ["sarsa1"]
    md, _ = guiding_section(res, "", redraw(res, tmp_path / "figs"), tmp_path)
    text = "\n".join(md)
    assert "SARSA1 was still rising at the end, so a longer run could change them." in text
    assert text.count(": still rising") == 1


def test_an_interval_bound_a_rounding_error_from_zero_is_zero():
    assert st.interval_sign(2e-18, 0.06) == 0 and st.interval_sign(1e-3, 0.06) == 1
    assert st.interval_sign(-0.06, -1e-17) == 0 and st.interval_sign(-0.06, -1e-3) == -1
    assert st.interval_sign(float("nan"), 1.0) == 0


def test_the_end_trend_is_the_slope_over_the_last_half_per_window():
    """A known ramp: seed k's scores rise by exactly 0.01 per trial in the last half, so the
    slope per 50-trial window is 0.5 in every seed (exact up to rounding; the bootstrap interval
    of a constant is that constant); a run flat at 0.3 has slope 0 exactly; shorter than two
    windows, no trend."""
    trials, window = 400, 50
    ramp = np.tile(np.r_[np.zeros(trials // 2), np.arange(trials // 2) * 0.01], (6, 1))
    span, (m, lo, hi) = st.end_trend(ramp, window)
    assert span == 200
    assert m == pytest.approx(0.5, abs=1e-12) and lo == pytest.approx(0.5, abs=1e-9)
    assert st.interval_sign(lo, hi) == 1
    flat = np.full((6, trials), 0.3)
    assert st.end_trend(flat, window)[1][0] == pytest.approx(0.0, abs=1e-12)
    # two windows at least: a 150-trial run with 50-trial windows spans 100 trials
    assert st.end_trend(ramp[:, :150], window)[0] == 100
    assert st.end_trend(ramp[:, :99], window) is None


def _with_config(folder: Path, **changes) -> Path:
    cfg = yaml.safe_load((folder / "config.yaml").read_text())
    cfg.update(changes)
    (folder / "config.yaml").write_text(yaml.safe_dump(cfg, sort_keys=False))
    return folder


def test_the_references_run_apart_are_a_table_beside_the_learners(tmp_path, capture_folders):
    """configs/guiding/references.yaml's results: described, tabulated with their rate over all
    their trials, the oracle's rate the learners' ceiling; in the rebuild command; without
    them, one sentence naming the config that produces them."""
    guiding, _ = write_guiding(tmp_path / "g", rates({"sarsa1": 0.1, "sarsa2": 0.15,
                                                      "mlrl": 0.4}, seed=1))
    refs = np.zeros((20, 10), bool)
    refs[:, :9] = True                                 # the oracle: 9 of 10 in every seed
    refs_dir, _ = write_guiding(tmp_path / "r", {"oracle": refs, "random": np.zeros((20, 10), bool)})
    _with_config(refs_dir, name="guiding-references", seeds=20, trials=10, summary_window=10,
                 learners={"oracle": {"kind": "reference", "target": "oracle"},
                           "random": {"kind": "reference", "target": "random"}})
    folders = dict(zip(("paper", "sigma015", "sweep"), capture_folders), guiding=guiding,
                   guiding_references=refs_dir)
    md = build_report(folders, tmp_path / "a" / "reproduction.md").read_text()
    body = md.split("### The references, run apart")[1].split("\n### ")[0]
    assert "20 seeds × 10 trials each" in body
    assert "Fig. 8 draws their rates as dotted levels, marked 'own run'" in body
    assert "| Oracle | 20 | 0.900 [0.900, 0.900] | 180 of 200 |" in body
    assert "| Random | 20 | 0.000 [0.000, 0.000] | 0 of 200 |" in body
    mlrl_late = read_success(guiding)["mlrl"][:, -WINDOW:].mean()
    assert f"{mlrl_late / 0.9:.0%} of Oracle's rate" in md
    assert f"--guiding-references {refs_dir}" in md
    # Fig. 8 draws them from their own run: dotted at their mean over all their trials, the
    # learners' curves over the learners' 200 trials (not cut to the references' 10)
    both = replace(load_results(guiding), beside=load_results(refs_dir))
    fig = fg.guiding_success_rate(both, (), WINDOW, tmp_path / "f8")
    assert fig.references == {"oracle": pytest.approx(0.9), "random": 0.0}
    assert fig.labels["oracle"] == "Oracle (180 successes): 0.900, own run"
    assert fig.lines["mlrl"][0][-1] == TRIALS and set(fig.lines) == {"sarsa1", "sarsa2", "mlrl"}
    alone = fg.guiding_success_rate(load_results(guiding), (), WINDOW, tmp_path / "f8a")
    assert alone.references == {}
    folders.pop("guiding_references")
    md = build_report(folders, tmp_path / "b" / "reproduction.md").read_text()
    body = md.split("### The references, run apart")[1].split("\n### ")[0].strip()
    assert body == ("No guiding results were given (--guiding-references FOLDER); `mlrl train "
                    "configs/guiding/references.yaml` produces them (then rerun `mlrl report`).")


def test_the_claim_at_every_length_the_run_reached(tmp_path):
    """A run continued to 1,000 trials: a row at 400 and at 1,000, each the trials before it
    (checked against numpy on the written trials), MLRL rising to 400 then flat."""
    rng = np.random.default_rng(3)
    p = np.where(np.arange(1000) < 400, np.linspace(0.05, 0.5, 1000), 0.5)
    success = {"sarsa1": rng.random((SEEDS, 1000)) < 0.2, "sarsa2": rng.random((SEEDS, 1000)) < 0.1,
               "mlrl": rng.random((SEEDS, 1000)) < p}
    folder = _with_config(write_guiding(tmp_path / "g", success)[0], trials=1000)
    from mlrl_cli.tasks.guiding.lengths import length_rows, lengths_markdown, success_matrices

    scores = success_matrices(folder, ["sarsa1", "sarsa2", "mlrl"])
    assert all(np.array_equal(scores[n], success[n]) for n in success)
    rows = length_rows(scores, WINDOW, "mlrl", ("sarsa1", "sarsa2"))
    assert [r["trials"] for r in rows] == [400, 1000]
    at400 = success["mlrl"][:, 350:400].mean(1) - success["sarsa1"][:, 350:400].mean(1)
    assert rows[0]["differences"]["sarsa1"][0] == pytest.approx(at400.mean())
    assert st.interval_sign(*rows[0]["trends"]["mlrl"][1][1:]) == 1      # rising to 400
    assert st.interval_sign(*rows[1]["trends"]["mlrl"][1][1:]) == 0      # flat at the end
    text = "\n".join(lengths_markdown(rows, WINDOW, "mlrl"))
    assert "| 400 |" in text and "| 1,000 |" in text
    res = load_results(folder)
    md, _ = guiding_section(res, "", redraw(res, tmp_path / "f"), tmp_path)
    assert "### The claim at every length the run reached" in "\n".join(md)


def test_a_trained_agents_film_beside_the_figures_is_linked(tmp_path):
    guiding, _ = write_guiding(tmp_path / "g", rates({"sarsa1": 0.1, "sarsa2": 0.15,
                                                      "mlrl": 0.4}, seed=1))
    res = load_results(guiding)
    md_dir = tmp_path / "docs"
    film = md_dir / "figures" / "guiding-paper" / "mlrl-trained-seed3.gif"
    film.parent.mkdir(parents=True)
    film.write_bytes(b"GIF89a")
    md = "\n".join(guiding_section(res, "", redraw(res, film.parent), md_dir)[0])
    assert "### A trained agent to watch" in md
    assert "[MLRL, seed 3, greedy](figures/guiding-paper/mlrl-trained-seed3.gif)" in md
    assert f"--agent {guiding} --learner mlrl --seed 3" in md


def test_the_run_stops_where_sarsa1_and_mlrl_are_flat_whatever_sarsa2_does():
    """Issue 22's rule: continued until SARSA1 and MLRL are flat within noise. Synthetic
    successes of 20 seeds x 1,000 trials: flat ones at a fixed rate, a rising one from 0 to 0.9
    over the run (its slope, 0.045 per 50 trials, is far outside a flat one's interval)."""
    from mlrl_cli.tasks.guiding.lengths import length_rows, lengths_markdown

    rng = np.random.default_rng(5)
    flat = lambda p: rng.random((20, 1000)) < p                          # noqa: E731
    rising = lambda: rng.random((20, 1000)) < np.linspace(0.0, 0.9, 1000)  # noqa: E731

    def said(scores):
        rows = length_rows(scores, 50, "mlrl", ("sarsa1", "sarsa2"))
        return lengths_markdown(rows, 50, "mlrl")[2]

    assert said({"sarsa1": flat(0.4), "sarsa2": rising(), "mlrl": flat(0.45)}).endswith(
        "At 1,000 trials SARSA1 and MLRL are flat within noise: the run has reached where they "
        "stop rising, the rule it is continued by (SARSA2 still rising).")
    assert "At 1,000 trials MLRL is still rising: the run goes on" in said(
        {"sarsa1": flat(0.4), "sarsa2": flat(0.1), "mlrl": rising()})


def _write_eval(folder: Path, parts: list[tuple[str, float, np.ndarray, np.ndarray, int]],
                trials: int = 4) -> None:
    """eval.parquet: a part per (learner, epsilon, seeds, their rates, trials trained), with
    `trials` rows a seed whose mean success is the seed's rate (rounded to a quarter)."""
    out = folder / "eval.parquet"
    out.mkdir()
    for k, (name, epsilon, seeds, per_seed, trained) in enumerate(parts):
        wins = np.concatenate([np.arange(trials) < round(r * trials) for r in per_seed])
        df = pd.DataFrame({"learner": name, "seed": np.repeat(seeds, trials),
                           "trial": np.tile(np.arange(trials), len(seeds)), "success": wins,
                           "return": wins * 10.0, "steps": 40, "trained": trained,
                           "epsilon": epsilon, "max_steps": 0})
        pq_write(out / f"part-{k:04d}.parquet", df)


def pq_write(path: Path, df: pd.DataFrame) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    pq.write_table(pa.Table.from_pandas(df, preserve_index=False), path)


def _table_rows(md: list[str]) -> dict[str, list[str]]:
    return {cells[0]: cells for line in "\n".join(md).splitlines()
            if line.startswith("| ") and not line.startswith("| learner")
            for cells in [line.strip("| ").split(" | ")]}


def test_online_and_greedy_rates_stand_side_by_side_per_seed(tmp_path):
    """The greedy evaluation (epsilon 0 only) beside the online last-window rate, learner by
    learner in config order, the difference taken seed by seed (seeds met in any order, over
    several parts); a reference beside its rate over all its trials; an evaluation of another
    length of the run named and left out; a learner never evaluated absent; no evaluation, no
    section."""
    from mlrl_cli.tasks.guiding.report import online_and_greedy

    success = rates({"sarsa1": 0.3, "sarsa2": 0.1, "mlrl": 0.5}, seed=2)
    success["oracle"] = np.zeros((SEEDS, TRIALS), bool)
    success["oracle"][:, :TRIALS // 2] = True          # all its trials: 0.5, its last: 0
    folder, _ = write_guiding(tmp_path / "g", success)
    _with_config(folder, learners={**LEARNERS, "oracle": {"kind": "reference",
                                                          "target": "oracle"}})
    assert online_and_greedy(load_results(folder), None, WINDOW, "##") == []
    rng = np.random.default_rng(4)
    greedy = {"mlrl": rng.integers(0, 5, SEEDS) / 4, "sarsa1": np.full(SEEDS, 0.25),
              "oracle": np.full(SEEDS, 0.75)}
    seeds = np.arange(SEEDS)
    shuffled = rng.permutation(SEEDS)                   # MLRL's seeds: out of order, 2 parts
    _write_eval(folder, [("mlrl", 0.0, shuffled[:4], greedy["mlrl"][shuffled[:4]], TRIALS),
                         ("mlrl", 0.0, shuffled[4:], greedy["mlrl"][shuffled[4:]], TRIALS),
                         ("sarsa1", 0.0, seeds, greedy["sarsa1"], TRIALS),
                         ("sarsa2", 0.0, seeds, np.ones(SEEDS), TRIALS - 50),   # stale
                         ("oracle", 0.0, seeds, greedy["oracle"], TRIALS),
                         ("mlrl", 0.05, seeds, np.ones(SEEDS), TRIALS)])
    md = online_and_greedy(load_results(folder), None, WINDOW, "##")
    assert md[0] == "### Online and greedy at the end"
    rows = _table_rows(md)
    assert list(rows) == ["SARSA1", "MLRL", "Oracle"]
    for name in ("sarsa1", "mlrl", "oracle"):
        cells = rows[display(name)]
        on = (success[name].mean(axis=1) if name == "oracle"
              else success[name][:, -WINDOW:].mean(axis=1))
        assert cells[1] == str(SEEDS)
        assert cells[2] == (f"{TRIALS:,}" if name != "oracle" else "– (a reference)")
        assert cells[3] == fmt_ci(*st.estimate((on,), st.mean)) + (" (all)" if name == "oracle"
                                                                   else "")
        assert cells[4] == fmt_ci(*st.estimate((greedy[name],), st.mean))
        # only the interval depends on pairing each seed's greedy rate with its online one
        assert cells[5] == fmt_ci(*st.estimate((greedy[name] - on,), st.mean))
    assert "Not shown: SARSA2 (evaluated after 150 trials, its run has 200: `mlrl eval` it " \
           "again)." in md[-2]
    # the greedy rates compared as the claim's verdict compares the online ones (SARSA2's
    # evaluation is of another length: no comparison with it)
    d = st.estimate((greedy["mlrl"], greedy["sarsa1"]), st.mean_difference)
    assert f"compares the online ones: MLRL − SARSA1 {fmt_ci(*d)} (" in md[-2]
    assert "MLRL − SARSA2" not in md[-2]


def display(name: str) -> str:
    from mlrl_cli.plots.names import display_name

    return display_name(name)


def test_references_stand_beside_one_experiment_only(tmp_path):
    from mlrl_cli.plots.load import with_references

    guiding, _ = write_guiding(tmp_path / "g", rates({"sarsa1": 0.1, "sarsa2": 0.15,
                                                      "mlrl": 0.4}, seed=1))
    refs, _ = write_guiding(tmp_path / "r", {"oracle": np.ones((20, 10), bool)})
    _with_config(refs, seeds=20, trials=10, summary_window=10,
                 learners={"oracle": {"kind": "reference", "target": "oracle"}})
    res, their = load_results(guiding), load_results(refs)
    assert with_references(res, their).references_beside().keys() == {"oracle"}
    for a, b in ((replace(res, swept=["task.time_limit"]), their),
                 (res, replace(their, swept=["task.time_limit"]))):
        with pytest.raises(ResultsError, match="stand beside one experiment, not a sweep"):
            with_references(a, b)


def test_mlrl_plot_draws_references_run_apart_and_refuses_what_cannot_stand_there(
        tmp_path, capture_folders, monkeypatch):
    """`mlrl plot DIR --references REFS`: Fig. 8 with REFS' references dotted, marked 'own
    run'; REFS without references, or of another task, is one line and exit 2."""
    from mlrl_cli.cli import app

    guiding, _ = write_guiding(tmp_path / "g", rates({"sarsa1": 0.1, "sarsa2": 0.15,
                                                      "mlrl": 0.4}, seed=1))
    oracle = np.zeros((20, 10), bool)
    oracle[:, :7] = True                               # 7 of 10 in every seed
    refs, _ = write_guiding(tmp_path / "r", {"oracle": oracle})
    _with_config(refs, name="guiding-references", seeds=20, trials=10, summary_window=10,
                 learners={"oracle": {"kind": "reference", "target": "oracle"}})
    drawn = []
    real = fg.guiding_success_rate
    monkeypatch.setattr(fg, "guiding_success_rate", lambda *a: drawn.append(real(*a)) or drawn[-1])
    result = CliRunner().invoke(app, ["plot", str(guiding), "--out", str(tmp_path / "figs"),
                                      "--workers", "1", "--references", str(refs)])
    assert result.exit_code == 0, result.output
    assert (tmp_path / "figs" / "success_rate.png").is_file()
    (fig,) = drawn
    assert fig.references == {"oracle": pytest.approx(0.7)}
    assert fig.labels["oracle"].endswith(": 0.700, own run")
    for wrong, needle in ((guiding, "holds no references (learners of kind: reference), only "
                                    "sarsa1, sarsa2, mlrl"),
                          (capture_folders[0], "results of the capture task, not of the "
                                               "guiding task")):
        result = CliRunner().invoke(app, ["plot", str(guiding), "--out", str(tmp_path / "x"),
                                          "--workers", "1", "--references", str(wrong)])
        assert result.exit_code == 2 and needle in result.output, result.output
        assert len(result.output.strip().splitlines()) == 1
