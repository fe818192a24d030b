"""`mlrl schema`: the JSON Schema of configs, from the pydantic models; the committed copies under
docs/schema/ are its output, every shipped config names its schema in its first line and
validates against it."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import jsonschema
import pytest
import yaml

from mlrl_cli.config import json_schema, load_experiment

ROOT = Path(__file__).resolve().parents[1]
SCHEMAS = ROOT / "docs" / "schema"
CONFIGS = sorted((ROOT / "configs").glob("*/*.yaml"))


def _schema_file(config: Path) -> str:
    return "sweep.json" if "base" in yaml.safe_load(config.read_text()) else "experiment.json"


@pytest.mark.parametrize("sweep", [False, True], ids=["experiment", "sweep"])
def test_mlrl_schema_prints_the_committed_schema(sweep):
    res = subprocess.run([sys.executable, "-m", "mlrl_cli", "schema", *(["--sweep"] * sweep)],
                         capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert res.returncode == 0, res.stderr
    printed = json.loads(res.stdout)
    assert printed == json_schema(sweep)
    committed = json.loads((SCHEMAS / ("sweep.json" if sweep else "experiment.json")).read_text())
    assert printed == committed, "docs/schema is out of date: run `mlrl schema [--sweep]`"
    jsonschema.Draft202012Validator.check_schema(printed)


@pytest.mark.parametrize("config", CONFIGS, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_every_shipped_config_names_its_schema_and_validates_against_it(config):
    first = config.read_text().splitlines()[0]
    assert first == f"# yaml-language-server: $schema=../../docs/schema/{_schema_file(config)}"
    schema = json.loads((SCHEMAS / _schema_file(config)).read_text())
    jsonschema.validate(yaml.safe_load(config.read_text()), schema)


def test_the_schema_refuses_what_the_models_refuse():
    schema = json_schema()
    good = yaml.safe_load((ROOT / "configs/gym/cliffwalking.yaml").read_text())
    load_experiment(ROOT / "configs/gym/cliffwalking.yaml")   # the models take it too
    for bad in ({**good, "trails": 5},                                     # an unknown key
                {**good, "task": {**good["task"], "max_steps": 5}},         # one in the task
                {**good, "task": {**good["task"], "kind": "chess"}},        # an unknown kind
                {**good, "learners": {"x": {"kind": "td", "target": "sarsa", "layers": "no"}}}):
        with pytest.raises(jsonschema.ValidationError):
            jsonschema.validate(bad, schema)
