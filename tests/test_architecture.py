"""The layout holds: imports point one way, with no cycle (imports inside functions counted too);
no module outside mlrl_cli/tasks/ names a task kind; each kind is complete and cheap to name."""
from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

from mlrl_cli import tasks
from mlrl_cli.tasks.kind import TaskConfig, TaskKind

PACKAGE = Path(__file__).resolve().parents[1] / "mlrl_cli"

# Layers, lowest first: a module imports its own group or a group of a lower rank; groups of
# one rank (core, the plot kit and the classic POMDPs; experiments and analysis) do not import
# each other.
GROUPS = {
    "foundations": (0, ("mlrl_cli.errors", "mlrl_cli.schema", "mlrl_cli.results",
                        "mlrl_cli.plain_parts", "mlrl_cli.lifeline")),
    "core": (1, ("mlrl_cli.core",)),
    "plot kit": (1, ("mlrl_cli.plots",)),
    "classic POMDPs": (1, ("mlrl_cli.pomdp",)),
    "tasks": (2, ("mlrl_cli.tasks",)),
    "config": (3, ("mlrl_cli.config",)),
    "experiments": (4, ("mlrl_cli.experiments",)),
    "analysis": (4, ("mlrl_cli.analysis",)),
    "cli": (5, ("mlrl_cli.cli", "mlrl_cli.cli_plot", "mlrl_cli.cli_render", "mlrl_cli.__main__",
                "mlrl_cli")),
}


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = path
    return out


MODULES = _modules()


def _group(module: str) -> str:
    """The group of the longest prefix that names the module (the package root last)."""
    best = max(((g, p) for g, (_, prefixes) in GROUPS.items() for p in prefixes
                if module == p or module.startswith(p + ".")), key=lambda gp: len(gp[1]))
    return best[0]


def _imports(module: str) -> set[str]:
    """The mlrl_cli modules `module` imports, anywhere in it (functions included)."""
    path = MODULES[module]
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package.split(".")[:len(package.split(".")) - node.level + 1]
                                + ([base] if base else []))
            # `from package import submodule` imports the submodule
            names = [f"{base}.{a.name}" if f"{base}.{a.name}" in MODULES else base
                     for a in node.names]
        else:
            continue
        found |= {n for n in names if n.split(".")[0] == "mlrl_cli"}
    return {_known(n) for n in found} - {module}


def _known(name: str) -> str:
    while name not in MODULES:
        name = name.rpartition(".")[0]
    return name


GRAPH = {m: _imports(m) for m in MODULES}


def test_imports_point_one_way():
    wrong = []
    for module, targets in GRAPH.items():
        group = _group(module)
        rank = GROUPS[group][0]
        for target in targets:
            other = _group(target)
            if other != group and GROUPS[other][0] >= rank:
                wrong.append(f"{module} ({group}) imports {target} ({other})")
    assert not wrong, "\n".join(wrong)


def test_the_training_run_does_not_import_the_figure_kit():
    """Running experiments (mlrl train, sweep, eval) reads results through results.py, their
    one reader; the plot kit is the figures' and the report's."""
    wrong = [f"{module} imports {target}" for module, targets in GRAPH.items()
             if _group(module) == "experiments" for target in targets
             if _group(target) == "plot kit"]
    assert not wrong, "\n".join(wrong)


def test_a_task_kind_imports_no_other_kind():
    wrong = []
    for module, targets in GRAPH.items():
        parts = module.split(".")
        if parts[:2] != ["mlrl_cli", "tasks"] or len(parts) < 3 or parts[2] not in tasks.names():
            continue
        for target in targets:
            t = target.split(".")
            if t[:2] == ["mlrl_cli", "tasks"] and len(t) > 2 and t[2] in tasks.names() \
                    and t[2] != parts[2]:
                wrong.append(f"{module} imports {target}")
    assert not wrong, "\n".join(wrong)


def test_the_import_graph_has_no_cycle():
    """Depth first over every import, module-level or inside a function."""
    state: dict[str, int] = {}          # 1: on the path, 2: done
    path: list[str] = []

    def visit(m: str):
        state[m] = 1
        path.append(m)
        for t in sorted(GRAPH[m]):
            if state.get(t) == 1:
                cycle = path[path.index(t):] + [t]
                pytest.fail("import cycle: " + " -> ".join(cycle))
            if t not in state:
                visit(t)
        path.pop()
        state[m] = 2

    for m in sorted(GRAPH):
        if m not in state:
            visit(m)


def _docstrings(tree: ast.AST) -> set[int]:
    ids = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                ids.add(id(body[0].value))
    return ids


def _outside_tasks():
    """(where, node) of every node of the modules outside mlrl_cli/tasks/ but their docstrings."""
    for module, path in MODULES.items():
        if module == "mlrl_cli.tasks" or module.startswith("mlrl_cli.tasks."):
            continue
        tree = ast.parse(path.read_text())
        skip = _docstrings(tree)
        for node in ast.walk(tree):
            if id(node) not in skip:
                yield f"{path.relative_to(PACKAGE.parent)}:{getattr(node, 'lineno', 0)}", node


def test_no_module_outside_tasks_names_a_task_kind():
    """Outside mlrl_cli/tasks/, a kind is reached through the registry with the name a config
    gives; a string equal to a kind's name (to compare a kind with, or to look one up by) is a
    task's knowledge leaking out of its folder."""
    kinds = set(tasks.names())
    found = [f"{where}: {node.value!r}" for where, node in _outside_tasks()
             if isinstance(node, ast.Constant) and node.value in kinds]
    assert not found, "\n".join(found)


def test_the_check_finds_a_comparison_with_a_kind(tmp_path):
    """The check above can tell: a comparison outside tasks/ is caught."""
    tree = ast.parse('if cfg.task.kind == "guiding":\n    pass\n')
    hits = [n for n in ast.walk(tree) if isinstance(n, ast.Constant) and n.value in tasks.names()]
    assert len(hits) == 1


@pytest.mark.parametrize("name", tasks.names())
def test_every_registered_kind_is_complete(name):
    kind = tasks.get(name)
    assert isinstance(kind, TaskKind) and kind.name == name
    assert issubclass(kind.config_model, TaskConfig)
    assert kind.config_model.model_fields["kind"].default == name
    for model in kind.references:
        assert model.model_fields["kind"].annotation.__args__ == ("reference",)
        assert model.model_fields["target"].annotation.__args__
    for method in ("components", "binning", "agent_view"):
        assert getattr(type(kind), method) is not getattr(TaskKind, method), f"{name}.{method}"
    assert any(getattr(type(kind), m) is not getattr(TaskKind, m)
               for m in ("run_unit", "run_units")), f"{name}: neither run_unit nor run_units"


def test_naming_a_kind_and_loading_configs_import_no_heavy_module():
    """The registry is lazy: a config loads its own kind's config models only, not another
    kind, nor the envs, compiled kernels or figures of any."""
    root = PACKAGE.parent
    code = ("import sys; from mlrl_cli.config import load_experiment; "
            f"load_experiment('{root}/configs/capture/smoke.yaml'); "
            "print('mlrl_cli.tasks.guiding' in sys.modules); "
            f"load_experiment('{root}/configs/guiding/smoke.yaml'); "
            "print([m for m in ('numba', 'pymunk', 'cv2', 'matplotlib', 'scipy') "
            "if m in sys.modules])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "[]"]


def _kind_fields() -> set[str]:
    return {name for kind in tasks.all_kinds() if kind.experiment_fields
            for name in kind.experiment_fields.model_fields}


def test_a_kinds_experiment_fields_are_its_own():
    """The fields of one kind's experiments (the capture task's dominance snapshots, the guiding
    predictor) are defined by the kind and named by no module outside tasks/: the shared
    experiment config has none of them, nor does a config of another kind."""
    from mlrl_cli.config import ExperimentConfig, experiment_model

    own = _kind_fields()
    assert own >= {"dominance_snapshots", "dominance_maps", "predictor"}
    assert not own & set(ExperimentConfig.model_fields)
    for kind in tasks.all_kinds():
        mine = set(kind.experiment_fields.model_fields) if kind.experiment_fields else set()
        assert set(experiment_model(kind.name).model_fields) & own == mine, kind.name
    found = [f"{where}: {name}" for where, node in _outside_tasks()
             if (name := node.value if isinstance(node, ast.Constant)
                 else getattr(node, "attr", None)) in own]
    assert not found, "\n".join(found)


def test_only_the_results_module_and_the_kinds_name_result_files():
    """results.py names the files every results folder has; a kind names its own (the capture
    task's dominance.parquet, the guiding task's predictor.json); nothing else spells one."""
    from mlrl_cli import results

    found = {}
    for module, path in MODULES.items():
        if module.startswith("mlrl_cli.tasks."):
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Constant) and isinstance(node.value, str) \
                    and node.value.endswith((".parquet", ".json", ".npz")) \
                    and not node.value.startswith((".", "*", "part-")):
                found.setdefault(node.value, set()).add(module)
    assert found == {results.TRIALS: {"mlrl_cli.results"}, results.MANIFEST: {"mlrl_cli.results"},
                     results.EVAL: {"mlrl_cli.results"}}


def test_the_report_options_are_the_kinds_report_inputs():
    """`mlrl report` has an option per report input of the kinds, defaulting to the folder its
    producer writes (results/<the config's name>), then --out and --workers."""
    import typer.main
    import yaml

    from mlrl_cli.cli import app

    command = typer.main.get_command(app).commands["report"]
    options = {p.opts[0]: p.default for p in command.params}
    inputs = tasks.report_inputs()
    assert len(inputs) == 9        # capture 3, guiding 2, the classic POMDPs 4
    assert list(options) == [i.flag for i in inputs] + ["--out", "--workers"]
    for i in inputs:
        config = PACKAGE.parent / i.producer.split()[-1]
        assert options[i.flag] == Path("results") / yaml.safe_load(config.read_text())["name"]


def test_a_kinds_experiment_config_reaches_a_fresh_process_pickled():
    """Units go to workers pickled, and a Dask worker is a fresh process, which has not made
    the kind's experiment model yet: pickle finds it by name."""
    import pickle

    from mlrl_cli.config import load_experiment

    configs = [load_experiment(PACKAGE.parent / f"configs/{c}.yaml")
               for c in ("capture/smoke", "guiding/smoke")]
    code = ("import pickle, sys; cs = pickle.loads(sys.stdin.buffer.read()); "
            "print([(type(c).__name__, c.model_dump_json()) for c in cs])")
    out = subprocess.run([sys.executable, "-c", code], input=pickle.dumps(configs),
                         capture_output=True, check=True)
    assert out.stdout.decode().strip() == str([(type(c).__name__, c.model_dump_json())
                                               for c in configs])
    assert [type(c).__name__ for c in configs] == ["ExperimentConfig[capture]",
                                                   "ExperimentConfig[guiding]"]


@pytest.mark.parametrize("name", tasks.names())
def test_every_kinds_runner_is_built_on_the_one_skeleton(name):
    """Each kind's run module runs its units on tasks/unit.py (UnitRun, UnitResult) and defines
    no result type of its own (the dataclasses CaptureResult, GuidingResult, EpisodeResult
    were three near-twins)."""
    module = f"mlrl_cli.tasks.{name}.run"
    assert "mlrl_cli.tasks.unit" in GRAPH[module]
    tree = ast.parse(MODULES[module].read_text())
    dataclasses = [n.name for n in ast.walk(tree) if isinstance(n, ast.ClassDef)
                   and any(getattr(d, "id", None) == "dataclass" for d in n.decorator_list)]
    assert not dataclasses, dataclasses
    # its trials run as a UnitLoop on run_loops, which reports the progress (the kind does not)
    loops = [n.name for n in ast.walk(tree) if isinstance(n, ast.ClassDef)
             and any(getattr(b, "id", None) == "UnitLoop" for b in n.bases)]
    assert loops, f"{module}: no UnitLoop"
    calls = {getattr(n.func, "id", getattr(n.func, "attr", None)) for n in ast.walk(tree)
             if isinstance(n, ast.Call)}
    assert "run_loops" in calls and "progress" not in calls


def _guiding_records(least: int) -> set[str]:
    """The named tuples of the guiding world (tasks/guiding) with at least `least` fields."""
    names = set()
    for path in (PACKAGE / "tasks" / "guiding").glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ClassDef) and any(getattr(b, "id", None) == "NamedTuple"
                                                      for b in node.bases):
                if sum(isinstance(f, ast.AnnAssign) for f in node.body) >= least:
                    names.add(node.name)
    return names


def test_records_of_many_fields_are_built_by_name():
    """Parameters travel by name (STYLE.md): a named tuple of the guiding world with five
    fields or more (Scene, GuidedRules, Lens, Percept, ...) is built with keywords, never
    positionally."""
    records = _guiding_records(5)
    assert {"Scene", "GuidedRules", "WorldParams", "Lens", "QuickLook", "Percept"} <= records
    wrong = []
    for module, path in MODULES.items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Call) and getattr(node.func, "id", None) in records \
                    and (node.args or not node.keywords):
                wrong.append(f"{path.relative_to(PACKAGE.parent)}:{node.lineno} {node.func.id}")
    assert not wrong, "\n".join(wrong)
