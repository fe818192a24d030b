"""What mlrl prints survives a log: every bracket of its help and messages is printed (rich
would take `[default: ...]`, `[s]` or `'.[guiding]'` for markup and drop it), and a table
piped to a file is printed whole, no name cut nor wrapped."""
from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest
import typer.main
from typer.testing import CliRunner

from mlrl_cli.cli import app, user_errors
from mlrl_cli.errors import ConfigError

ROOT = Path(__file__).resolve().parents[1]
COMMAND = typer.main.get_command(app)
BRACKETED = re.compile(r"\[[^\[\]]+\]")


def _flat(text: str) -> str:
    return " ".join(text.split())


def _bracketed(command) -> list[str]:
    texts = [command.help or ""] + [getattr(p, "help", None) or "" for p in command.params]
    return [b for t in texts for b in BRACKETED.findall(_flat(t))]


@pytest.mark.parametrize("name", sorted(COMMAND.commands))
def test_help_prints_every_bracket_of_its_source(name):
    result = CliRunner().invoke(app, [name, "--help"], env={"COLUMNS": "80"})
    assert result.exit_code == 0, result.output
    shown = _flat(result.output)
    for text in _bracketed(COMMAND.commands[name]):
        assert _flat(text) in shown, f"mlrl {name} --help lost {text!r}"


def test_the_check_sees_brackets_in_help():
    """The check above has something to find: the options' help holds brackets."""
    assert "[default: results/<name>]" in _bracketed(COMMAND.commands["train"])
    assert "[s]" in _bracketed(COMMAND.commands["render"])


ERRORS = [
    (["train", "no[guiding].yaml"], "no[guiding].yaml: no such config file"),
    (["plot", "gone[1]"], "gone[1]"),
    (["eval", "gone[2]"], "gone[2]"),
    (["render", str(ROOT / "configs/gym/cliffwalking.yaml"), "--out", "film[3].txt"],
     "--out film[3].txt: unknown extension '.txt'"),
    (["train", str(ROOT / "configs/gym/cliffwalking.yaml"), "--set", "seeds=[1, 1]"],
     "seeds must be distinct"),
]


@pytest.mark.parametrize("args,expected", ERRORS, ids=[a[0] for a, _ in ERRORS])
def test_an_error_prints_its_brackets(args, expected, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 2, result.output
    assert expected in result.output
    assert len(result.output.strip().splitlines()) == 1, result.output


def test_the_install_hint_keeps_its_extra(capsys):
    def fails():
        raise ConfigError("the guiding task needs pymunk: pip install -e '.[guiding]'")

    with pytest.raises(typer.Exit):
        user_errors(fails)()
    assert "pip install -e '.[guiding]'" in capsys.readouterr().err


def _piped(tmp_path: Path, args: list[str]) -> str:
    """What `mlrl ARGS` writes to a file as its stdout (no terminal, no COLUMNS)."""
    env = {"PATH": "/usr/bin:/bin", "COLUMNS": "", "TERM": "dumb"}
    with open(tmp_path / "stdout.txt", "w") as stdout:
        subprocess.run([sys.executable, "-m", "mlrl_cli", *args], stdout=stdout,
                       stderr=subprocess.PIPE, check=True, cwd=tmp_path, env=env)
    return (tmp_path / "stdout.txt").read_text()


def _whole(text: str, names: tuple[str, ...], tables: int = 2) -> None:
    """Every name whole on its own row of a table; no row wrapped, nothing cut; the table
    lines of at most `tables` widths."""
    rows = [line for line in text.splitlines() if line.startswith("│")]
    assert set(names) <= {line.split("│")[1].strip() for line in rows}, text
    assert "…" not in text
    assert len({len(line) for line in text.splitlines() if line[:1] in "┏┃┡│└"}) <= tables


def test_tables_piped_to_a_file_are_whole(tmp_path):
    """The capture smoke config, trained and plotted with stdout a file: every learner's
    name whole on its own row, no row wrapped onto a second line."""
    smoke = ["--set", "seeds=2", "--set", "trials=100", "--set", "summary_window=50",
             "--set", "dominance_snapshots=[50, 100]", "--set", "dominance_maps=[100]"]
    out = tmp_path / "r"
    for args in (["train", str(ROOT / "configs/capture/smoke.yaml"), "--out", str(out),
                  "--workers", "1", *smoke], ["plot", str(out), "--workers", "1"]):
        _whole(_piped(tmp_path, args), ("sarsa1", "sarsa2", "mlrl", "reference1", "reference2",
                                        "optimal_full", "optimal_belief"))


def test_a_classic_pomdps_exact_levels_piped_to_a_file_are_whole(tmp_path):
    """The tables `mlrl train` adds for a classic POMDP (its exact levels, each learner's
    greedy policy valued) are whole in a log too: `sarsa_lambda` was cut at 80 columns."""
    text = _piped(tmp_path, ["train", str(ROOT / "configs/pomdp/tiger.yaml"), "--out",
                             str(tmp_path / "r"), "--workers", "1", "--set", "seeds=2",
                             "--set", "trials=20", "--set", "summary_window=10"])
    assert "best memoryless" in text, text
    _whole(text, ("sarsa1", "q_learning", "sarsa_lambda", "q_lambda"), tables=4)


def test_the_command_list_shows_each_commands_summary_whole():
    result = CliRunner().invoke(app, ["--help"], env={"COLUMNS": "80"})
    shown = _flat(result.output)
    for name, command in COMMAND.commands.items():
        assert _flat(command.short_help) in shown, name
