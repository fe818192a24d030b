"""Issue 20: a local worker killed by a signal costs only its own job. The pool is mended,
the other jobs go on, the dead worker's job runs once more, and a job that dies again is
reported once, with the signal. The kill is made in a forked worker by a patched compute_job
(the workers are forks of this process, so they run the patch)."""
from __future__ import annotations

import io
import os
import signal

from rich.console import Console

from mlrl_cli.cli import failure_table
from mlrl_cli.config import load_experiment
from mlrl_cli.experiments import runner
from mlrl_cli.experiments.plan import run_plan
from mlrl_cli.experiments.runner import Point
from mlrl_cli.schema import to_yaml
from tests.test_cli_train import ROOT, tree_bytes

SETS = ["seeds_per_unit=1", "trials=200", "dominance_snapshots=[100, 200]",
        "dominance_maps=[200]", "summary_window=50"]
VICTIM = (2,)


def _run(out, workers=2):
    cfg = load_experiment(ROOT / "configs/capture/smoke.yaml", SETS)
    text = io.StringIO()
    outcome = run_plan([Point(cfg)], out, "train", to_yaml(cfg), workers, None,
                       Console(file=text, width=200))
    return outcome, text.getvalue()


def _killing(monkeypatch, marker=None):
    """compute_job that kills its worker on the victim's seeds (only once, with `marker`)."""
    real = runner.compute_job

    def compute_job(job, out, on_trials=None):
        if job.units[0].seeds == VICTIM and (marker is None or not marker.exists()):
            if marker is not None:
                marker.touch()
            os.kill(os.getpid(), signal.SIGKILL)
        return real(job, out, on_trials)

    monkeypatch.setattr(runner, "compute_job", compute_job)


def test_a_killed_worker_is_replaced_and_its_job_retried(tmp_path, monkeypatch):
    clean, _ = _run(tmp_path / "clean")
    assert not clean.failed
    _killing(monkeypatch, marker=tmp_path / "killed-once")
    outcome, text = _run(tmp_path / "killed")
    assert (tmp_path / "killed-once").exists()    # the kill happened
    assert not outcome.failed and outcome.done == clean.done == 7 * 4
    assert tree_bytes(tmp_path / "killed") == tree_bytes(tmp_path / "clean")


def test_a_job_that_kills_its_worker_twice_is_reported_once_with_the_signal(tmp_path, monkeypatch):
    _killing(monkeypatch)
    outcome, text = _run(tmp_path / "killed")
    assert outcome.done == 7 * 3                  # every other job went on
    assert len(outcome.failed) == 7               # the victim's units, one per learner
    assert {u.seeds for u, _ in outcome.failed} == {VICTIM}
    assert {err for _, err in outcome.failed} == {"worker killed by SIGKILL"}
    assert text.count("worker killed by SIGKILL") == 1, text   # said once, not per unit
    table = io.StringIO()
    Console(file=table, width=300).print(failure_table(outcome.failed, outcome.total))
    rendered = table.getvalue()
    assert "7 of 28 units failed" in rendered and rendered.count("SIGKILL") == 1
    assert "sarsa1, seed 2" in rendered and "mlrl, seed 2" in rendered
