"""An env of one's own (docs/own-env.md, issue 33): the example of docs/examples/, trained from
another working directory without PYTHONPATH; evaluated with its registered step limit; its
results folder moved and its project deleted: eval, plot, render --agent and load_agent from an
empty working directory all work, write nothing outside the folder and leave its run files'
bytes as they were. And the one-line errors of a module that is missing or registers nothing."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from mlrl_cli import tasks
from mlrl_cli.config import load_experiment
from mlrl_cli.errors import ConfigError

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "docs/examples"
ENV = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
SMALL = ["--set", "trials=120", "--set", "seeds=2", "--set", "seeds_per_unit=2"]


def mlrl(*args, cwd: Path) -> subprocess.CompletedProcess:
    res = subprocess.run([sys.executable, "-m", "mlrl_cli", *map(str, args)], cwd=cwd, env=ENV,
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    return res


def run_files(folder: Path) -> dict[str, bytes]:
    """What mlrl train wrote: every file but eval's and plot's own."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file() and p.relative_to(folder).parts[0] not in ("eval.parquet", "figures")}


def test_the_example_env_end_to_end_from_a_moved_folder(tmp_path):
    project, first, second = tmp_path / "project", tmp_path / "a", tmp_path / "b"
    shutil.copytree(EXAMPLE, project, ignore=shutil.ignore_patterns("__pycache__"))
    first.mkdir()
    second.mkdir()
    folder = tmp_path / "results" / "four"
    mlrl("train", project / "fourbythree.yaml", "--out", folder, *SMALL, cwd=first)
    res = mlrl("eval", folder, "--trials", "20", cwd=first)   # no --max-steps: its own 100
    assert "mlrl" in res.stdout and (folder / "eval.parquet").is_dir()
    assert (folder / "fourbythree.py").read_bytes() == (project / "fourbythree.py").read_bytes()

    moved = tmp_path / "elsewhere" / "four"
    moved.parent.mkdir()
    folder.rename(moved)
    shutil.rmtree(project)            # the folder stands alone
    before = run_files(moved)
    mlrl("eval", moved, "--trials", "20", "--epsilon", "0.1", cwd=second)
    mlrl("plot", moved, "--workers", "1", cwd=second)
    film = tmp_path / "film.png"
    res = mlrl("render", "--agent", moved, "--learner", "mlrl", "--seed", "1", "--out", film,
               cwd=second)
    assert "frames" in res.stdout and film.stat().st_size > 0
    code = ("from mlrl_cli import load_agent\n"
            f"agent = load_agent({str(moved)!r}, 'mlrl', 1)\n"
            "obs, _ = agent.env.reset(seed=3)\n"
            "print(agent.env.spec.id, agent.env.spec.max_episode_steps, "
            "agent.act(obs, greedy=True))")
    out = subprocess.run([sys.executable, "-c", code], cwd=second, env=ENV, capture_output=True,
                         text=True, check=True).stdout.split()
    assert out[:2] == ["FourByThree-v0", "100"] and 0 <= int(out[2]) < 4
    assert run_files(moved) == before
    assert list(second.iterdir()) == [] and list(first.iterdir()) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a", "b", "elsewhere", "film.png",
                                                          "results"]


QUIET = '''
import gymnasium as gym
from gymnasium import spaces


class Quiet(gym.Env):
    observation_space = spaces.Discrete(2)
    action_space = spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return 0, {}

    def step(self, action):
        return 1, 1.0, True, False, {}
'''


def _config(folder: Path, task: str) -> Path:
    path = folder / "own.yaml"
    path.write_text(f"name: own\ntask: {{kind: gymnasium, {task}}}\nseeds: 1\ntrials: 2\n"
                    "learners:\n  one: {kind: td, layers: [{inputs: {s: 2}}]}\n")
    return path


def test_a_missing_module_is_one_line(tmp_path):
    path = _config(tmp_path, 'id: "nowhere_module:Nowhere-v0"')
    with pytest.raises(ConfigError, match=r"task.id 'nowhere_module:Nowhere-v0': no module "
                       r"named 'nowhere_module' in .* \(the working directory\) or the "
                       "installed packages"):
        load_experiment(path)


def test_a_module_that_registers_nothing_says_so(tmp_path):
    (tmp_path / "quiet_a.py").write_text(QUIET)
    path = _config(tmp_path, 'id: "quiet_a:Quiet-v0"')
    with pytest.raises(ConfigError) as e:
        load_experiment(path)
    message = str(e.value)
    assert "the module quiet_a" in message and "registers no env 'Quiet-v0'" in message
    assert "gymnasium.register(id='Quiet-v0'" in message and "task.entry_point" in message
    assert len(message.splitlines()) == 1


def test_a_module_in_the_working_directory_alone_is_found(tmp_path, monkeypatch):
    """The module beside neither the config nor installed: found in the working directory
    (the second place looked in); from another working directory, the one-line error."""
    project, configs = tmp_path / "project", tmp_path / "configs"
    project.mkdir(), configs.mkdir()
    (project / "quiet_w.py").write_text(QUIET + "\ngym.register(id='QuietW-v0', "
                                        "entry_point=Quiet, max_episode_steps=5)\n")
    path = _config(configs, 'id: "quiet_w:QuietW-v0"')
    monkeypatch.chdir(configs)
    with pytest.raises(ConfigError, match="no module named 'quiet_w'"):
        load_experiment(path)
    monkeypatch.chdir(project)
    cfg = load_experiment(path)
    from mlrl_cli.tasks.gymnasium.envs import registered_limit

    assert registered_limit(cfg.task) == 5


def test_an_entry_point_names_the_class_and_its_limit_is_the_configs(tmp_path):
    """The class of a module that registers nothing, by task.entry_point: made under the id;
    eval then needs a limit (none registered), which task.max_episode_steps gives."""
    (tmp_path / "quiet_b.py").write_text(QUIET)
    cfg = load_experiment(_config(tmp_path, 'id: QuietB-v0, entry_point: "quiet_b:Quiet"'))
    kind = tasks.get(cfg.task.kind)
    with pytest.raises(ConfigError, match="--max-steps: QuietB-v0 has no step limit"):
        kind.evaluation_config(cfg, None)
    limited = load_experiment(_config(tmp_path, 'id: QuietB-v0, entry_point: "quiet_b:Quiet", '
                                                "max_episode_steps: 7"))
    assert kind.evaluation_config(limited, None).task.max_episode_steps == 7
    with pytest.raises(ConfigError, match="the module quiet_b has no 'Loud'"):
        load_experiment(_config(tmp_path, 'id: QuietC-v0, entry_point: "quiet_b:Loud"'))


def test_an_imports_list_registers_before_the_env_is_made(tmp_path):
    (tmp_path / "quiet_d.py").write_text(QUIET + "\ngym.register(id='QuietD-v0', "
                                         "entry_point=Quiet, max_episode_steps=9)\n")
    cfg = load_experiment(_config(tmp_path, "id: QuietD-v0, imports: [quiet_d]"))
    kind = tasks.get(cfg.task.kind)
    assert kind.evaluation_config(cfg, None) == cfg      # its registered limit: 9
    from mlrl_cli.tasks.gymnasium.envs import registered_limit

    assert registered_limit(cfg.task) == 9
    assert "imports" not in load_experiment(ROOT / "configs/gym/cliffwalking.yaml").task \
        .model_dump()      # a task without them dumps as before: the same unit names


def test_a_dask_worker_finds_the_env_in_the_results_folder(tmp_path):
    """A Dask worker is a fresh process that never imported the module nor saw the config's
    folder: it finds the copy the results folder keeps (the units run with the folder's
    config.yaml's folder searched first)."""
    import distributed    # a [test] dependency

    project = tmp_path / "project"
    shutil.copytree(EXAMPLE, project, ignore=shutil.ignore_patterns("__pycache__"))
    (project / "sweep.yaml").write_text("name: four-sweep\nbase: fourbythree.yaml\n"
                                        "grid: {task.kwargs.slip: [0.1, 0.3]}\nseeds: 2\n"
                                        "learners: [mlrl]\n")
    out = tmp_path / "sweep"
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        res = mlrl("sweep", project / "sweep.yaml", "--out", out, "--set", "trials=30",
                   "--scheduler", cluster.scheduler_address, cwd=tmp_path)
    assert "mlrl" in res.stdout and (out / "fourbythree.py").is_file()
    assert len(list((out / "trials.parquet").glob("part-*.parquet"))) == 2
