"""`mlrl sweep` through the real CLI: resumption after SIGKILL, executors, failures."""
from __future__ import annotations

import os
import random
import shutil
import signal
import subprocess
import time
from pathlib import Path

import pandas as pd
import pytest

from mlrl_cli.experiments.runner import plan_units
from mlrl_cli.experiments.sweep import load_sweep
from mlrl_cli.results import LOCK, TRIALS, agent_path, part_path
from tests.test_cli_train import MLRL, ROOT, like_a_terminal, mlrl, tree_bytes
from tests.test_results_lock import holder

SWEEP = ROOT / "configs/capture/smoke-sweep.yaml"
# the numpy engine makes each unit slow enough (~0.5 s) to be killed in the middle of a sweep;
# it gives the very bytes the numba engine gives (tested in test_capture_core), and the engine
# is no part of a unit's identity: the runs a test does not interrupt take the fast one (FAST)
FAST = ["--set", "trials=300", "--set", "dominance_snapshots=[150, 300]"]
SLOW = ["--set", "engine=numpy", *FAST]
UNITS = len(plan_units(load_sweep(SWEEP, [])[2]))   # points x learners x seed blocks: 28


def test_sweep_dataset_has_one_column_per_swept_field(tmp_path):
    res = mlrl("sweep", SWEEP, "--out", tmp_path / "s")
    assert res.returncode == 0, res.stderr
    trials = pd.read_parquet(tmp_path / "s" / "trials.parquet")
    assert sorted(trials["task.agent_var"].unique()) == [0.0225, 0.15]
    assert len(trials) == 2 * 7 * 4 * 400     # 7 learners (smoke.yaml's)
    assert not trials.duplicated(["task.agent_var", "learner", "seed", "trial"]).any()
    dom = pd.read_parquet(tmp_path / "s" / "dominance.parquet")
    assert sorted(dom["task.agent_var"].unique()) == [0.0225, 0.15]
    # the point sigma^2 = 0.0225 is exactly what `mlrl train` of the base gives
    train = tmp_path / "t"
    assert mlrl("train", ROOT / "configs/capture/smoke.yaml", "--out", train).returncode == 0
    one = trials[trials["task.agent_var"] == 0.0225].drop(columns="task.agent_var")
    key = ["learner", "seed", "trial"]
    pd.testing.assert_frame_equal(
        one.sort_values(key).reset_index(drop=True),
        pd.read_parquet(train / TRIALS).sort_values(key).reset_index(drop=True))
    assert "task.agent_var" in res.stdout and "0.15" in res.stdout


def _start(out: Path, *extra):
    return subprocess.Popen([*MLRL, "sweep", str(SWEEP), "--out", str(out), *SLOW, *extra],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True, preexec_fn=like_a_terminal, text=True)


def _parts(out: Path) -> int:
    """Units done: a trials part and the agent written after it (a unit is done when both are)."""
    folder = out / TRIALS
    return sum(p.is_file() and agent_path(out, p.stem.removeprefix("part-")).is_file()
               for p in folder.glob("part-*.parquet")) if folder.is_dir() else 0


def _wait_for_parts(proc, out: Path, n: int, timeout=120.0):
    deadline = time.monotonic() + timeout
    while _parts(out) < n:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "the sweep made no progress"
        time.sleep(0.02)


def test_sigkill_at_any_moment_then_rerun_gives_the_uninterrupted_dataset(tmp_path):
    reference = tmp_path / "ref"
    res = mlrl("sweep", SWEEP, "--out", reference, *FAST)
    assert res.returncode == 0, res.stderr
    expected = tree_bytes(reference)
    total = UNITS
    out = tmp_path / "killed"
    rng = random.Random(0)
    kills = 0
    per_job = UNITS // 4  # a seed block's learners run as one job, write their parts together
    # one worker: jobs end one at a time, so each kill can leave work for the next run
    while _parts(out) < total - per_job and kills < 3:
        proc = _start(out, "--workers", "1")
        _wait_for_parts(proc, out, min(total, _parts(out) + 1))
        time.sleep(rng.uniform(0, 0.4))
        os.killpg(proc.pid, signal.SIGKILL)  # the CLI and its workers, mid-unit
        proc.wait()
        kills += 1
    assert 0 < _parts(out) < total, "no kill landed in the middle of the sweep"
    res = mlrl("sweep", SWEEP, "--out", out, *FAST)     # resumed on the other engine
    assert res.returncode == 0, res.stderr
    assert "units already complete, skipped" in res.stderr
    assert tree_bytes(out) == expected
    assert not list(out.rglob("*.tmp"))


def test_ctrl_c_stops_promptly_keeps_completed_units(tmp_path):
    out = tmp_path / "int"
    proc = _start(out)
    _wait_for_parts(proc, out, 2)
    t0 = time.monotonic()
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    assert time.monotonic() - t0 < 10
    assert proc.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    kept = _parts(out)
    assert kept >= 2
    res = mlrl("sweep", SWEEP, "--out", out, *FAST)
    assert res.returncode == 0 and f"{kept} of {UNITS} units already complete" in res.stderr


def test_workers_1_2_and_a_dask_cluster_write_the_same_bytes(tmp_path):
    distributed = pytest.importorskip("distributed")  # a [test] dependency: always present in CI
    outs = {w: tmp_path / f"w{w}" for w in (1, 2)}
    for w, out in outs.items():
        res = mlrl("sweep", SWEEP, "--out", out, "--workers", w)
        assert res.returncode == 0, res.stderr
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        res = mlrl("sweep", SWEEP, "--out", tmp_path / "dask", "--scheduler",
                   cluster.scheduler_address, timeout=600)
        assert res.returncode == 0, res.stderr
        # a sweep on Dask holds its folder as a local run does
        held = tmp_path / "held"
        proc = holder(held)
        try:
            res = mlrl("sweep", SWEEP, "--out", held, "--scheduler", cluster.scheduler_address)
            assert res.returncode == 2 and f"in use by another mlrl run (process {proc.pid}" \
                in res.stderr, res.stderr
            assert [p.name for p in held.iterdir()] == [LOCK]
        finally:
            proc.kill()
            proc.wait()
    one = tree_bytes(outs[1])
    assert len(one) == UNITS + 4  # a trial part a unit; dominance parts for mlrl only (2 points x 2 blocks)
    assert tree_bytes(outs[2]) == one
    assert tree_bytes(tmp_path / "dask") == one


@pytest.mark.parametrize("workers", ["1", "2"])
def test_a_failing_unit_is_reported_others_go_on_rerun_retries_it(tmp_path, workers):
    out = tmp_path / "f"
    _, _, points = load_sweep(SWEEP, [])
    units = plan_units(points)
    victim = units[7]
    assert mlrl("sweep", SWEEP, "--out", out).returncode == 0
    for sub in ("trials.parquet", "dominance.parquet"):  # the folder stays this sweep's
        shutil.rmtree(out / sub)
    blocker = part_path(out, TRIALS, victim.name)
    blocker.mkdir(parents=True)  # a directory where the unit's part must go: its write fails
    (blocker / "x").write_text("in the way")
    res = mlrl("sweep", SWEEP, "--out", out, "--workers", workers)
    assert res.returncode == 1
    assert f"1 of {UNITS} units failed" in res.stderr
    assert victim.learner in res.stderr and "task.agent_var" in res.stderr
    assert "Error" in res.stderr  # the error's last line
    assert _parts(out) == UNITS - 1
    shutil.rmtree(blocker)
    res = mlrl("sweep", SWEEP, "--out", out)
    assert res.returncode == 0 and f"{UNITS - 1} of {UNITS} units already complete" in res.stderr
    assert _parts(out) == UNITS


def test_a_folder_of_another_run_is_refused(tmp_path):
    out = tmp_path / "x"
    assert mlrl("train", ROOT / "configs/capture/smoke.yaml", "--out", out).returncode == 0
    before = tree_bytes(out)
    res = mlrl("sweep", SWEEP, "--out", out)
    assert res.returncode == 2 and "different" in res.stderr and res.stderr.count("\n") == 1
    assert tree_bytes(out) == before
    stranger = tmp_path / "stranger"
    stranger.mkdir()
    (stranger / "notes.txt").write_text("mine")
    res = mlrl("sweep", SWEEP, "--out", stranger)
    assert res.returncode == 2 and "not an mlrl results folder" in res.stderr


@pytest.mark.parametrize("content,needle", [
    ("name: s\nbase: smoke.yaml\ngrid: {task.agent_vr: [0.1]}\n", "task.agent_vr: unknown field"),
    ("name: s\nbase: smoke.yaml\ngrid: {task.agent_var: [-1.0]}\n", "task.agent_var: Input should be greater"),
    ("name: s\nbase: nope.yaml\ngrid: {task.agent_var: [0.1]}\n", "no such config file"),
    ("name: s\nbase: smoke.yaml\ngrid: {task.agent_var: []}\n", "grid"),
    ("name: s\nbase: smoke.yaml\ngrid: {task.agent_var: [0.1]}\nlearners: [sarsa9]\n", "sarsa9"),
    ("name: s\nbase: smoke.yaml\ngrid: {task.agent_var: [0.1]}\nworkers: 3\n", "workers: unknown field"),
])
def test_bad_sweep_files(tmp_path, content, needle):
    shutil.copy(ROOT / "configs/capture/smoke.yaml", tmp_path / "smoke.yaml")
    path = tmp_path / "sweep.yaml"
    path.write_text(content)
    res = mlrl("sweep", path, "--out", tmp_path / "never")
    assert res.returncode == 2, res.stderr
    assert res.stderr.count("\n") == 1 and needle in res.stderr, res.stderr
    assert not (tmp_path / "never").exists()


def test_an_unreachable_scheduler_is_one_line_and_nothing_written(tmp_path, monkeypatch):
    """Within the timeout Dask's config gives it (1 s here; 10 s by default)."""
    monkeypatch.setenv("DASK_MLRL__SCHEDULER_TIMEOUT", "1s")
    start = time.monotonic()
    res = mlrl("sweep", SWEEP, "--out", tmp_path / "never", "--scheduler", "tcp://127.0.0.1:1")
    assert time.monotonic() - start < 9        # not the default's 10 s of trying
    assert res.returncode == 2 and res.stderr.count("\n") == 1
    assert "--scheduler tcp://127.0.0.1:1: cannot reach a Dask scheduler" in res.stderr
    assert not (tmp_path / "never").exists()


@pytest.mark.parametrize("setting", ["abc", "0s"])
def test_a_bad_scheduler_timeout_is_one_line(tmp_path, monkeypatch, setting):
    monkeypatch.setenv("DASK_MLRL__SCHEDULER_TIMEOUT", setting)
    res = mlrl("sweep", SWEEP, "--out", tmp_path / "never", "--scheduler", "tcp://127.0.0.1:1")
    assert res.returncode == 2 and res.stderr.count("\n") == 1, res.stderr
    assert f"mlrl.scheduler-timeout: a duration such as 10s or 1m, got {setting!r}" in res.stderr
    assert not (tmp_path / "never").exists()


def test_trial_counter_counts_each_trial_once():
    from rich.progress import Progress

    from mlrl_cli.experiments.execute import _TrialCounter

    _, _, points = load_sweep(SWEEP, [])
    unit = plan_units(points)[0]
    with Progress(disable=True) as progress:
        bar = progress.add_task("t", total=unit.n_trials)
        counter = _TrialCounter(progress, bar)
        counter.report(unit.name, 300)
        assert progress.tasks[0].completed == 300
        counter.end(unit)
        counter.report(unit.name, 500)  # a late report of a finished unit
        assert progress.tasks[0].completed == unit.n_trials
