"""`mlrl plot --workers N`: the figures drawn in worker processes are the figures drawn here (the
same files, byte for byte, and the same data plotted); a worker's error is the user's one line
with exit code 2; Ctrl-C leaves no process behind; the command's own process never imports
matplotlib."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from typer.testing import CliRunner

from mlrl_cli.analysis.draw import draw_results
from mlrl_cli.analysis.load import load_results
from mlrl_cli.analysis.workers import FigureWorkers, WorkerLost
from mlrl_cli.errors import ConfigError, ResultsError
from mlrl_cli.tasks.capture import figures as capture_fig
from tests.test_cli_train import MLRL, ROOT, like_a_terminal
from tests.test_plots import (config, dominance_frame, plot_app, random_d1, random_success,
                              trials_frame, write_parts)

SNAPSHOTS = (100, 300, 600)      # three or more: "D_1 against trials" is drawn too
GRID = {"task.agent_var": [0.01, 0.15]}


def sweep_folder(folder: Path) -> Path:
    """A two-point sweep with D_1: every kind of capture figure, and the sweep figure."""
    folder.mkdir(parents=True)
    (folder / "config.yaml").write_text(yaml.safe_dump(config(snapshots=SNAPSHOTS),
                                                       sort_keys=False))
    (folder / "sweep.yaml").write_text(yaml.safe_dump({"grid": GRID}))
    trials, dominance = [], []
    for k, var in enumerate(GRID["task.agent_var"]):
        trials.append(trials_frame(random_success(seed=k), {"task.agent_var": var}))
        dominance.append(dominance_frame(random_d1(snapshots=SNAPSHOTS, seed=10 + k),
                                         extra={"task.agent_var": var}))
    write_parts(folder / "trials.parquet", pd.concat(trials, ignore_index=True), 3)
    write_parts(folder / "dominance.parquet", pd.concat(dominance, ignore_index=True))
    return folder


def files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def assert_same(a, b, where: str = "") -> None:
    """Two figure results (dataclasses of arrays, dicts, paths) hold the same values."""
    if hasattr(a, "__dataclass_fields__"):
        assert type(a) is type(b), where
        for name in a.__dataclass_fields__:
            assert_same(getattr(a, name), getattr(b, name), f"{where}.{name}")
    elif isinstance(a, dict):
        assert list(a) == list(b), where
        for k in a:
            assert_same(a[k], b[k], f"{where}[{k!r}]")
    elif isinstance(a, (tuple, list)):
        assert len(a) == len(b), where
        for k, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f"{where}[{k}]")
    elif isinstance(a, np.ndarray):
        np.testing.assert_array_equal(np.ma.getdata(a), np.ma.getdata(b), err_msg=where)
        np.testing.assert_array_equal(np.ma.getmaskarray(a), np.ma.getmaskarray(b),
                                      err_msg=where)
    elif isinstance(a, float) and np.isnan(a):
        assert np.isnan(b), where
    else:
        assert a == b, where


def test_one_worker_and_two_write_the_same_files_and_plot_the_same_data(tmp_path):
    folder = sweep_folder(tmp_path / "sweep")
    outs = {}
    for n in (1, 2):
        out = tmp_path / f"w{n}"
        result = CliRunner().invoke(plot_app(), [str(folder), "--out", str(out),
                                                 "--workers", str(n)])
        assert result.exit_code == 0, result.output
        outs[n] = files(out)
    assert list(outs[1]) == list(outs[2])
    assert {"summary.csv", "summary.md", "dominance.csv", "d1_trials_mlrl__task.agent_var=0.15.png",
            "late_capture_rate_vs_task.agent_var.png"} <= set(outs[1])
    for name in outs[1]:
        assert outs[1][name] == outs[2][name], name       # tables and PNGs, byte for byte
    res = load_results(folder)
    here = draw_results(res, tmp_path / "d1", ("png",))
    with FigureWorkers(2) as workers:
        there = draw_results(res, tmp_path / "d2", ("png",), workers)
    assert list(here.figures) == list(there.figures) and here.notes == there.notes
    for stem in here.figures:
        a, b = here.figures[stem], there.figures[stem]
        a.paths = [p.name for p in a.paths]
        b.paths = [p.name for p in b.paths]
        assert_same(a, b, stem)


def test_a_workers_error_is_one_line_and_exit_2(tmp_path, monkeypatch):
    """A ResultsError raised while a worker draws (forked after the patch, the workers have
    it) reaches the user as the CLI's one line."""
    def broken(res, point, learner, out_base, formats=("png",)):
        raise ResultsError(f"{res.folder}: a figure that cannot be drawn")

    monkeypatch.setattr(capture_fig, "first_layer_dominance", broken)
    folder = sweep_folder(tmp_path / "sweep")
    result = CliRunner().invoke(plot_app(), [str(folder), "--workers", "2"])
    assert result.exit_code == 2, result.output
    assert "a figure that cannot be drawn" in result.output
    assert "Traceback" not in result.output and len(result.output.strip().splitlines()) == 1


def test_the_pool_raises_a_jobs_error_and_a_lost_worker():
    with FigureWorkers(2) as workers:
        ok, bad = workers.submit(int), workers.submit(_config_error)
        assert ok.result() == 0
        with pytest.raises(ConfigError, match="one line") as caught:
            bad.result()
        assert "_config_error" in str(caught.value.__cause__)   # the worker's traceback
        lost = workers.submit(_exit_at_once)
        with pytest.raises(WorkerLost):
            lost.result(timeout=30)
        assert workers.submit(int).result(timeout=30) == 0     # the other worker goes on
    with pytest.raises(ConfigError, match="--workers 0"):
        FigureWorkers(0)


def _config_error():
    raise ConfigError("one line")


def _exit_at_once():
    os._exit(1)


def _alive(pid: int) -> bool:
    """Whether `pid` runs (a zombie has ended)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except (FileNotFoundError, ProcessLookupError):
        return False


def _descendants(pid: int) -> set[int]:
    children = {int(p.name) for p in Path("/proc").iterdir() if p.name.isdigit()
                and _parent(p) == pid}
    return children.union(*(_descendants(c) for c in children))


def _parent(proc: Path) -> int | None:
    try:
        return int(proc.joinpath("stat").read_text().rsplit(")", 1)[1].split()[1])
    except (FileNotFoundError, ProcessLookupError, IndexError):
        return None


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="workers fork on Linux only")
def test_ctrl_c_ends_the_command_and_its_workers(tmp_path):
    folder = sweep_folder(tmp_path / "sweep")
    # its own session: the Ctrl-C of a terminal, SIGINT to the foreground process group
    proc = subprocess.Popen([*MLRL, "plot", str(folder), "--out", str(tmp_path / "o"),
                             "--workers", "3"], cwd=ROOT, start_new_session=True,
                            preexec_fn=like_a_terminal,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    workers: set[int] = set()
    while len(workers) < 3 and time.monotonic() < deadline and proc.poll() is None:
        workers = _descendants(proc.pid)
        time.sleep(0.01)
    assert len(workers) == 3, "the workers did not start"
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode != 0 and "Traceback" not in err, err
    deadline = time.monotonic() + 10
    while any(_alive(p) for p in workers) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(_alive(p) for p in workers)


def test_the_commands_process_never_imports_matplotlib(tmp_path):
    folder = sweep_folder(tmp_path / "sweep")
    code = ("import sys; from mlrl_cli.cli import app\n"
            f"sys.argv = ['mlrl', 'plot', {str(folder)!r}, '--out', {str(tmp_path / 'o')!r}, "
            "'--workers', '2']\n"
            "try:\n    app()\nexcept SystemExit as e:\n    assert not e.code, e.code\n"
            "print('matplotlib' in sys.modules, file=sys.stderr)")
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.strip().splitlines()[-1] == "False", proc.stderr
    assert (tmp_path / "o" / "late_capture_rate_vs_task.agent_var.png").is_file()


def test_workers_out_of_range_is_one_line_and_exit_2(tmp_path):
    folder = sweep_folder(tmp_path / "sweep")
    result = CliRunner().invoke(plot_app(), [str(folder), "--workers", "0"])
    assert result.exit_code == 2, result.output
    assert result.output.strip() == "error: --workers 0: expected 1 or more"
    assert not (folder / "figures").exists()   # refused before anything was drawn
