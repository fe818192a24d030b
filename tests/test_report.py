"""`mlrl report`: claims judged by code on synthetic results whose answer is known, the report's
figures and links, and a missing results folder naming the command that makes it."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import typer
import yaml
from typer.testing import CliRunner

from mlrl_cli.analysis.load import load_results
from mlrl_cli.analysis.report import build_report
from mlrl_cli.cli import user_errors
from mlrl_cli.cli_plot import report
from mlrl_cli.errors import ResultsError
from mlrl_cli.tasks.capture import claims as cl
from mlrl_cli.tasks.capture.dominance import dominance_regions
from tests.test_plots import (L, N_X, N_Y, config, dominance_frame, random_success, trials_frame,
                              write_parts, write_results)

SEEDS, TRIALS = 8, 600


def region_d1(values: dict[str, float], seed: int = 0) -> np.ndarray:
    """D_1 [seed, n_x, n_y] set per region (stats.dominance_regions), with a little seed noise."""
    regions = dominance_regions(L, N_X, N_Y)
    rng = np.random.default_rng(seed)
    out = np.ones((SEEDS, N_X, N_Y))
    for name, v in values.items():
        if v == 1.0:
            out[:, regions[name]] = 1.0
            continue
        noise = rng.uniform(-0.02, 0.02, (SEEDS, 1))
        out[:, regions[name]] = np.clip(v + noise, 0, 1)
    return out


# The paper's picture: the first layer dominates early, gives way near the robot and at the edges.
PAPER_LIKE = {100: region_d1({"near robot": 0.9, "edge of sight": 0.9, "middle": 0.9}),
              600: region_d1({"near robot": 0.1, "edge of sight": 0.3, "middle": 0.8}, 1)}
# Edges never reached late (D_1 = 1 in every seed there) and no fall from early to late.
EDGES_UNTOUCHED = {100: region_d1({"near robot": 0.6, "edge of sight": 1.0, "middle": 0.9}),
                   600: region_d1({"near robot": 0.6, "edge of sight": 1.0, "middle": 0.9}, 2)}


def paper_like(folder: Path) -> Path:
    """MLRL beats SARSA1, ties SARSA2 exactly; SARSA1 below Reference 1; MLRL above it."""
    s = random_success(SEEDS, TRIALS, {"sarsa1": 0.15, "mlrl": 0.4, "reference1": 0.25,
                                       "reference2": 0.5})
    s["sarsa2"] = s["mlrl"].copy()
    s = {n: s[n] for n in ("sarsa1", "sarsa2", "mlrl", "reference1", "reference2")}
    return write_results(folder, s, config("capture-paper", trials=TRIALS, seeds=SEEDS),
                         PAPER_LIKE)


def contrary(folder: Path) -> Path:
    """SARSA1 beats MLRL and exceeds Reference 1."""
    s = random_success(SEEDS, TRIALS, {"sarsa1": 0.45, "sarsa2": 0.2, "mlrl": 0.3,
                                       "reference1": 0.25, "reference2": 0.5}, seed=4)
    return write_results(folder, s, config("capture-sigma015", trials=TRIALS, seeds=SEEDS),
                         EDGES_UNTOUCHED)


def sweep(folder: Path, grid: dict[float, float] | None = None) -> Path:
    """A σ² sweep; `grid` maps each σ² to MLRL's rate (the others are fixed fractions of it)."""
    folder.mkdir(parents=True)
    (folder / "config.yaml").write_text(yaml.safe_dump(
        config("capture-sigma-sweep", trials=TRIALS, seeds=SEEDS), sort_keys=False))
    grid = grid or {0.01: 0.5, 0.15: 0.1}
    (folder / "sweep.yaml").write_text(yaml.safe_dump({"grid": {"task.agent_var": list(grid)}}))
    trials, dom = [], []
    for k, (var, rate) in enumerate(grid.items()):
        rates = {"sarsa1": rate * 0.6, "sarsa2": rate * 0.8, "mlrl": rate,
                 "reference1": rate * 0.7, "reference2": rate * 1.2}
        trials.append(trials_frame(random_success(SEEDS, TRIALS, rates, seed=10 + k),
                                   {"task.agent_var": var}))
        dom.append(dominance_frame(PAPER_LIKE, extra={"task.agent_var": var}))
    write_parts(folder / "trials.parquet", pd.concat(trials, ignore_index=True))
    write_parts(folder / "dominance.parquet", pd.concat(dom, ignore_index=True))
    return folder


def verdicts(vs: list[cl.Verdict]) -> dict[str, str]:
    return {v.claim: v.verdict for v in vs}


def test_capture_claims_on_paper_like_results(tmp_path):
    res = load_results(paper_like(tmp_path / "p"))
    v = verdicts(cl.capture_claims(res, (), "mlrl"))
    assert v["MLRL reaches a higher capture rate than SARSA1 (Figs. 5, 6)"] == cl.SUPPORTED
    assert v["MLRL learns faster than SARSA1 (abstract; area under the curve)"] == cl.SUPPORTED
    assert v["MLRL reaches a higher capture rate than SARSA2 (Figs. 5, 6)"] == cl.NOT_SUPPORTED
    assert v["SARSA1 is bounded by Reference 1 (4.1: the best on (x, y) alone)"] == cl.SUPPORTED
    assert v["MLRL exceeds Reference 1, so it uses ẏ (4.1, implied by Fig. 5)"] == cl.SUPPORTED
    ev = {c.claim: c.evidence for c in cl.capture_claims(res, (), "mlrl")}
    late = res.runs[()]["mlrl"].last.mean()
    assert f"MLRL {late:.3f} [" in ev["MLRL reaches a higher capture rate than SARSA1 (Figs. 5, 6)"]
    assert "P(MLRL > SARSA2) = 0.50" in ev["MLRL reaches a higher capture rate than SARSA2 (Figs. 5, 6)"]


def test_capture_claims_on_contrary_results(tmp_path):
    res = load_results(contrary(tmp_path / "c"))
    v = verdicts(cl.capture_claims(res, (), "mlrl"))
    assert v["MLRL reaches a higher capture rate than SARSA1 (Figs. 5, 6)"] == cl.CONTRADICTED
    assert v["MLRL reaches a higher capture rate than SARSA2 (Figs. 5, 6)"] == cl.SUPPORTED
    assert v["SARSA1 is bounded by Reference 1 (4.1: the best on (x, y) alone)"] == cl.CONTRADICTED


def test_dominance_claims_follow_the_regions(tmp_path):
    res = load_results(paper_like(tmp_path / "p"))
    v = list(verdicts(cl.dominance_claims(res, (), "mlrl")).values())
    # two snapshots: step by step, judged on D_1 against trials, needs three (its own tests:
    # tests/test_dominance_trials.py)
    assert v == [cl.SUPPORTED] * 4 + [cl.UNTESTABLE]
    res = load_results(contrary(tmp_path / "c"))
    v = list(verdicts(cl.dominance_claims(res, (), "mlrl")).values())
    # dominates early; no fall; near robot below the middle; the edges were never left at D_1 = 1
    assert v == [cl.SUPPORTED, cl.NOT_SUPPORTED, cl.SUPPORTED, cl.UNTESTABLE, cl.UNTESTABLE]
    assert cl.untouched_fraction(EDGES_UNTOUCHED[600],
                                 dominance_regions(L, N_X, N_Y)["edge of sight"]) == 1.0


def test_no_dominance_makes_the_dominance_claims_untestable(tmp_path):
    folder = write_results(tmp_path / "n", random_success(SEEDS, TRIALS))
    res = load_results(folder)
    vs = cl.dominance_claims(res, (), "mlrl")
    assert {v.verdict for v in vs} == {cl.UNTESTABLE} and "missing" in vs[0].evidence


def test_difficulty_claim_on_the_sweep(tmp_path):
    res = load_results(sweep(tmp_path / "s"))
    v = cl.difficulty_claim(res)
    assert [x.verdict for x in v] == [cl.SUPPORTED] * 5
    assert "σ² = 0.01 minus σ² = 0.15" in v[0].evidence
    # lower at the end than at the start, but shown to rise on the way: not supported
    res = load_results(sweep(tmp_path / "bump", {0.01: 0.3, 0.05: 0.6, 0.15: 0.1}))
    v = cl.difficulty_claim(res)
    assert [x.verdict for x in v] == [cl.NOT_SUPPORTED] * 5
    assert "it rises from σ² = 0.01 to 0.05" in v[2].evidence


def test_report_is_built_with_figures_tables_and_verdicts(tmp_path):
    paper, s015, sw = paper_like(tmp_path / "p"), contrary(tmp_path / "c"), sweep(tmp_path / "s")
    stale = tmp_path / "docs" / "figures" / "capture-sigma-sweep" / "dominance_mlrl__old.png"
    stale.parent.mkdir(parents=True)
    stale.write_bytes(b"")
    out = build_report(dict(paper=paper, sigma015=s015, sweep=sw),
                       tmp_path / "docs" / "reproduction.md")
    assert not stale.exists()
    md = out.read_text()
    links = re.findall(r"\]\((figures/[^)]+)\)", md)
    assert len(links) >= 3 + 3 + 1 + 2 * 3
    assert all((out.parent / link).is_file() for link in links)
    assert "figures/capture-paper/capture_rate_ma2000.png" in links
    assert "figures/capture-sigma-sweep/late_capture_rate_vs_task.agent_var.png" in links
    glance = md.split("## The claims at a glance")[1].split("\n## ")[0]
    row = next(r for r in glance.splitlines() if r.startswith("| MLRL reaches a higher capture "
                                                               "rate than SARSA1"))
    assert [c.strip() for c in row.strip("|").split("|")][1:] == [
        "supported", "contradicted", "supported at 0.01, 0.15"]
    assert "| learner | seeds | first 100 | last 100 | auc | P(mlrl > learner) |" in md
    assert "Dominance of the first layer by region" in md
    assert f"--paper {paper}" in md                      # the rebuild command names the inputs


def report_app() -> typer.Typer:
    app = typer.Typer()
    app.command()(user_errors(report))
    app.command("noop")(lambda: None)                     # keeps `report` a named subcommand
    return app


@pytest.mark.parametrize("missing, command", [
    ("paper", "mlrl train configs/capture/paper.yaml"),
    ("sigma015", "mlrl train configs/capture/sigma015.yaml"),
    ("sweep", "mlrl sweep configs/capture/sigma-sweep.yaml"),
])
def test_a_missing_results_folder_names_its_command_exit_2(tmp_path, missing, command):
    folders = {"paper": tmp_path / "p", "sigma015": tmp_path / "c", "sweep": tmp_path / "s"}
    paper_like(folders["paper"]), contrary(folders["sigma015"])
    if missing != "sweep":
        sweep(folders["sweep"])
        folders[missing] = tmp_path / "absent"
    args = ["report", "--out", str(tmp_path / "docs" / "r.md")]
    for k, f in folders.items():
        args += [f"--{k}", str(f)]
    result = CliRunner().invoke(report_app(), args)
    assert result.exit_code == 2, result.output
    text = " ".join(result.output.split())
    assert command in text and "Traceback" not in result.output
    assert not (tmp_path / "docs" / "r.md").exists()


def test_a_train_folder_given_as_the_sweep_is_refused(tmp_path):
    with pytest.raises(ResultsError, match="not a sweep"):
        build_report(dict(paper=paper_like(tmp_path / "p"), sigma015=contrary(tmp_path / "c"),
                          sweep=paper_like(tmp_path / "p2")), tmp_path / "r.md")


def test_mlrl_report_through_the_real_app_missing_folder(tmp_path):
    from mlrl_cli.cli import app

    result = CliRunner().invoke(app, ["report", "--paper", str(tmp_path / "none"),
                                      "--out", str(tmp_path / "r.md")])
    assert result.exit_code == 2
    assert "mlrl train configs/capture/paper.yaml" in " ".join(result.output.split())
