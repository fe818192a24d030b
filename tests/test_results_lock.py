"""One run at a time per results folder: an OS lock on DIR/.lock, tried with real processes."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from mlrl_cli.results import LOCK, MANIFEST
from tests.test_cli_train import MLRL, ROOT, SMOKE, mlrl

# slow enough (numpy engine, ~1 s a unit) that the first run is still going when the second starts
LONG = ["--set", "engine=numpy", "--set", "trials=3000", "--set", "dominance_snapshots=[3000]"]
HOLDER = ("import sys, time; from pathlib import Path; from mlrl_cli.results import hold\n"
          "with hold(Path(sys.argv[1])):\n    print('held', flush=True); time.sleep(120)\n")


def listing(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file() and p.name != LOCK}


def wait_for(predicate, what: str, timeout: float = 60.0) -> None:
    end = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > end:
            pytest.fail(f"timed out waiting for {what}")
        time.sleep(0.05)


def holder(folder: Path) -> subprocess.Popen:
    """Another process holding `folder`, as a run does."""
    proc = subprocess.Popen([sys.executable, "-c", HOLDER, str(folder)], cwd=ROOT,
                            stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "held"
    return proc


def test_a_second_train_is_refused_naming_the_first_and_writes_nothing(tmp_path):
    out = tmp_path / "x"
    first = subprocess.Popen([*MLRL, "train", str(SMOKE), "--out", str(out), *LONG], cwd=ROOT,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                             start_new_session=True)
    try:
        wait_for(lambda: (out / MANIFEST).is_file(), "the first run's manifest")
        before = listing(out)
        second = mlrl("train", SMOKE, "--out", out, "--set", "trials=3000")
        assert first.poll() is None, "the first run ended before the second was tried"
        assert second.returncode == 2, second.stderr
        lines = second.stderr.strip().splitlines()
        assert len(lines) == 1 and "Traceback" not in second.stderr
        assert f"{out}: in use by another mlrl run (process {first.pid} on " in lines[0]
        after = listing(out)
        # the first run may have finished units meanwhile; the second wrote nothing of its own
        assert {k: v for k, v in after.items() if k in before} == before
        assert all(k.startswith(("trials.parquet/part-", "dominance.parquet/part-"))
                   for k in set(after) - set(before))
    finally:
        os.killpg(first.pid, signal.SIGKILL)
        first.wait()


def test_a_killed_holder_does_not_block_the_next_run(tmp_path):
    out = tmp_path / "k"
    proc = holder(out)
    refused = mlrl("train", SMOKE, "--out", out)
    assert refused.returncode == 2 and f"(process {proc.pid} on " in refused.stderr
    assert listing(out) == {}  # nothing but the lock file
    proc.kill()
    proc.wait()
    res = mlrl("train", SMOKE, "--out", out)
    assert res.returncode == 0, res.stderr
    assert (out / MANIFEST).is_file()


def test_a_folder_that_is_not_a_results_folder_gets_no_lock_file(tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    res = mlrl("train", SMOKE, "--out", tmp_path)
    assert res.returncode == 2 and "is not an mlrl results folder" in res.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]
