"""A unit's name (the hash of its identity) is how a results folder finds what it holds: a
run continues the units whose names it finds. The guiding paper run is continued over many
sessions (issue 22), so a change to the config's structure that renames its units would orphan
its results on disk. These names are pinned; change them only on purpose (and say so)."""
from __future__ import annotations

import hashlib

import pytest

from mlrl_cli.config import load_experiment
from mlrl_cli.experiments.runner import Point, plan_units
from tests.test_cli_train import ROOT

PINNED = {
    "configs/guiding/paper.yaml": (60, "34fcc668cf1007c37bc6", "a41a1a46142207b6"),
    "configs/guiding/references.yaml": (40, "efe7d435d42081f47d23", "c3be1edf0bd8e0da"),
}


@pytest.mark.parametrize("config", sorted(PINNED))
def test_the_guiding_runs_keep_their_unit_names(config):
    units = plan_units([Point(load_experiment(ROOT / config, []))])
    n, first, all_names = PINNED[config]
    assert len(units) == n and units[0].name == first
    assert hashlib.sha256(" ".join(u.name for u in units).encode()).hexdigest()[:16] == all_names


def test_trials_are_not_part_of_a_unit_name():
    """A run with more trials is the same units, continued."""
    short = plan_units([Point(load_experiment(ROOT / "configs/guiding/paper.yaml", ["trials=10"]))])
    long = plan_units([Point(load_experiment(ROOT / "configs/guiding/paper.yaml", ["trials=5000"]))])
    assert [u.name for u in short] == [u.name for u in long]
