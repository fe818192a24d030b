"""Learners of one run continued to different lengths (issue 34): `mlrl train --learner`
continues only the named learners, leaving the others' files as they were; the manifest
records each learner's length; plot and report read, draw and compare such a folder, two
learners over the trials both have and each at its own end."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from mlrl_cli.analysis.load import load_results
from mlrl_cli.analysis.report import redraw
from mlrl_cli.plots import stats as st
from mlrl_cli.plots.tables import display_rows, summary
from mlrl_cli.results import MANIFEST
from mlrl_cli.tasks.guiding import claims as cl
from mlrl_cli.tasks.guiding.lengths import length_rows, lengths_markdown, success_matrices
from mlrl_cli.tasks.guiding.report import guiding_section
from tests.test_cli_train import SMOKE, mlrl
from tests.test_report_guiding import SEEDS, WINDOW, _with_config, write_guiding

SHORT = ["--set", "engine=numpy", "--set", "dominance_snapshots=[100]",
         "--set", "dominance_maps=[100]"]


def files(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file() and p.name != ".lock"}


def test_train_learner_continues_only_it_and_equals_a_straight_run(tmp_path):
    out, straight = tmp_path / "apart", tmp_path / "straight"
    assert mlrl("train", SMOKE, "--out", out, "--set", "trials=100", *SHORT).returncode == 0
    before = files(out)
    res = mlrl("train", SMOKE, "--out", out, "--set", "trials=200", "--learner", "sarsa2", *SHORT)
    assert res.returncode == 0, res.stderr
    after = files(out)
    changed = {k for k in after if after[k] != before.get(k)}
    # two units of sarsa2 (seeds 0-1, 2-3): a trials part and an agent each, and the run files
    assert {k.split("/")[0] for k in changed} == {"trials.parquet", "agents", "config.yaml",
                                                  MANIFEST}
    assert sum(k.startswith("trials.parquet/") for k in changed) == 2
    assert sum(k.startswith("agents/") for k in changed) == 2
    lengths = json.loads((out / MANIFEST).read_text())["lengths"]
    assert lengths["sarsa2"] == 200 and lengths["sarsa1"] == lengths["mlrl"] == 100
    # the summary names only what was run
    assert "sarsa2" in res.stdout and "sarsa1" not in res.stdout
    assert mlrl("train", SMOKE, "--out", straight, "--set", "trials=200", *SHORT).returncode == 0
    full = files(straight)
    for k in changed - {"config.yaml", MANIFEST}:
        assert after[k] == full[k], k          # continued alone = a straight run, byte for byte
    # plot reads it, each learner checked against its own length, and says which is which
    res = mlrl("plot", out)
    assert res.returncode == 0, res.stderr
    summary_md = (out / "figures" / "summary.md").read_text()
    assert "run to different lengths" in summary_md
    # a learner the config lacks: one line, exit 2, nothing written
    plotted = files(out)
    res = mlrl("train", SMOKE, "--out", out, "--learner", "sarsa9", *SHORT)
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1
    assert "--learner sarsa9" in res.stderr and files(out) == plotted


def _smoke_with(tmp_path: Path, name: str, learners: tuple[str, ...], **changes) -> Path:
    raw = yaml.safe_load(SMOKE.read_text())
    raw["learners"] = {k: {**v, **changes.get(k, {})} for k, v in raw["learners"].items()
                       if k in learners}
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    return path


def test_a_learner_added_to_a_config_runs_alone_into_the_folder_of_the_run_before(tmp_path):
    two = _smoke_with(tmp_path, "two", ("sarsa1", "mlrl"))
    three = _smoke_with(tmp_path, "three", ("sarsa1", "mlrl", "sarsa2"))
    out, straight = tmp_path / "grown", tmp_path / "straight"
    run = ["--set", "trials=100", *SHORT]
    assert mlrl("train", two, "--out", out, *run).returncode == 0
    before = files(out)
    res = mlrl("train", three, "--out", out, *run)
    assert res.returncode == 0, res.stderr
    said = res.stdout + res.stderr
    assert "sarsa2 added" in said and "4 of 6 units already complete" in said
    after = files(out)
    # the old learners' parts and agents untouched; the folder is a straight run of three
    assert all(after[k] == v for k, v in before.items() if k not in ("config.yaml", MANIFEST))
    assert mlrl("train", three, "--out", straight, *run).returncode == 0
    assert after == files(straight)
    # a learner changed (not added) is another run: one line, exit 2, the folder as it was
    changed = _smoke_with(tmp_path, "changed", ("sarsa1", "mlrl", "sarsa2", "sarsa9"),
                          mlrl={"epsilon": 0.2})
    res = mlrl("train", changed, "--out", out, *run)
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert "adds learners" in res.stderr and files(out) == after


def test_a_learner_added_to_a_sweeps_base_runs_alone_into_the_sweeps_folder(tmp_path):
    for name, learners in (("two", ("sarsa1", "mlrl")), ("three", ("sarsa1", "mlrl", "sarsa2"))):
        base = _smoke_with(tmp_path, f"base-{name}", learners)
        (tmp_path / f"sweep-{name}.yaml").write_text(yaml.safe_dump(
            {"name": "grown-sweep", "base": base.name, "grid": {"task.agent_var": [0.0225, 0.15]}}))
    out, straight = tmp_path / "grown", tmp_path / "straight"
    run = ["--set", "trials=100", *SHORT]
    assert mlrl("sweep", tmp_path / "sweep-two.yaml", "--out", out, *run).returncode == 0
    res = mlrl("sweep", tmp_path / "sweep-three.yaml", "--out", out, *run)
    assert res.returncode == 0, res.stderr
    assert "8 of 12 units already complete" in res.stdout + res.stderr
    assert mlrl("sweep", tmp_path / "sweep-three.yaml", "--out", straight, *run).returncode == 0
    assert files(out) == files(straight)


@pytest.fixture
def apart(tmp_path) -> tuple[Path, dict[str, np.ndarray]]:
    """A guiding folder: SARSA1 and MLRL 400 trials, SARSA2 continued alone to 1,000."""
    rng = np.random.default_rng(7)
    success = {"sarsa1": rng.random((SEEDS, 400)) < 0.2,
               "sarsa2": rng.random((SEEDS, 1000)) < np.linspace(0.05, 0.6, 1000),
               "mlrl": rng.random((SEEDS, 400)) < 0.35}
    folder = _with_config(write_guiding(tmp_path / "g", success)[0], trials=1000)
    (folder / MANIFEST).write_text(json.dumps({
        "kind": "train", "plan": "x", "name": "guiding-paper", "units": 30,
        "lengths": {"sarsa1": 400, "sarsa2": 1000, "mlrl": 400}}))
    return folder, success


def test_a_folder_of_learners_of_different_lengths_is_read_drawn_and_compared(tmp_path, apart):
    folder, success = apart
    res = load_results(folder)
    runs = res.runs[()]
    assert {n: r.n_trials for n, r in runs.items()} == {"sarsa1": 400, "sarsa2": 1000, "mlrl": 400}
    # each learner's last window at its own end
    for name, arr in success.items():
        np.testing.assert_allclose(runs[name].last, arr[:, -WINDOW:].mean(axis=1))
    # Fig. 8: each curve to its own length
    fig8 = redraw(res, tmp_path / "figs").figures["success_rate"]
    assert fig8.lines["sarsa2"][0][-1] == 1000 and fig8.lines["mlrl"][0][-1] == 400
    # the summary table says which length each row is of
    head, rows = display_rows(summary(res), [], "mlrl", WINDOW)
    assert "trials" in head and rows[1][head.index("trials")] == "1,000"
    # the claim: against SARSA1 (same length) as before; against SARSA2 at each one's end and
    # over the 400 trials both have
    verdicts = cl.guiding_claims(res, "mlrl")
    assert set(verdicts) == {("sarsa1", "last"), ("sarsa1", "auc"), ("sarsa2", "last"),
                             ("sarsa2", "last_shared"), ("sarsa2", "auc_shared")}
    shared = success["mlrl"][:, 350:400].mean(1).mean() - success["sarsa2"][:, 350:400].mean(1).mean()
    ev = verdicts[("sarsa2", "last_shared")].evidence
    assert f"MLRL {success['mlrl'][:, 350:400].mean():.3f} [" in ev
    assert f"SARSA2 {success['sarsa2'][:, 350:400].mean():.3f} [" in ev
    assert f"difference {shared:.3f} [" in ev
    auc = verdicts[("sarsa2", "auc_shared")].evidence
    assert f"SARSA2 {success['sarsa2'][:, :400].mean():.3f} [" in auc
    own = verdicts[("sarsa2", "last")].evidence
    assert f"SARSA2 {success['sarsa2'][:, -WINDOW:].mean():.3f} [" in own
    # the lengths table: rows to 1,000, SARSA2 alone past 400, a difference only where both are
    scores = success_matrices(folder, list(success))
    rows = length_rows(scores, WINDOW, "mlrl", ("sarsa1", "sarsa2"))
    assert [r["trials"] for r in rows] == [400, 1000]
    assert set(rows[1]["rates"]) == {"sarsa2"} and rows[1]["differences"] == {}
    assert rows[0]["differences"]["sarsa2"][0] == pytest.approx(shared)
    assert st.interval_sign(*rows[1]["trends"]["sarsa2"][1][1:]) == 1   # rising to 1,000
    text = "\n".join(lengths_markdown(rows, WINDOW, "mlrl"))
    assert "SARSA2 at 1,000 trials: still rising" in text
    md = "\n".join(guiding_section(res, "", redraw(res, tmp_path / "f2"), tmp_path)[0])
    assert "over the last 50 of the 400 trials both have" in md
    assert "20 seeds" not in md and f"{SEEDS} seeds × 400 trials (SARSA2 1,000)" in md


def test_a_learner_continued_alone_and_flat_at_its_end_is_said(apart):
    folder, success = apart
    rng = np.random.default_rng(9)
    flat = {"sarsa1": rng.random((20, 1000)) < 0.4, "mlrl": rng.random((20, 1000)) < 0.45,
            "sarsa2": rng.random((20, 2000)) < 0.3}
    rows = length_rows(flat, 50, "mlrl", ("sarsa1", "sarsa2"))
    said = lengths_markdown(rows, 50, "mlrl")[2]
    assert said.endswith("SARSA2, continued alone, is flat within noise at its own end "
                         "(SARSA2 at 2,000 trials).")
