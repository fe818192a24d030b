"""docs/config-reference.md, generated from the config models: every field a user can write, with
its type, default, unit and source, as its description gives them (tests/test_config_docs.py
keeps the page in step with the models, and every description complete).

    python -m mlrl_cli.config_docs > docs/config-reference.md
"""
from __future__ import annotations

import re
import types
import typing

import pydantic

from mlrl_cli import config, tasks
from mlrl_cli.core import spec
from mlrl_cli.schema import Strict

SOURCES = ("paper", "spec", "choice", "the base", "all of them")
"""The words by which a description names where its default comes from."""


def roots() -> list[tuple[str, type[pydantic.BaseModel]]]:
    """The models a config is made of, each with where it sits in a config file."""
    out = [("", config.ExperimentConfig), ("(sweep file) ", config.SweepConfig),
           ("learners.NAME (kind: td) ", spec.TDLearnerConfig),
           ("learners.NAME.layers.K ", spec.LayerSpec)]
    for kind in tasks.all_kinds():
        out.append((f"task (kind: {kind.name}) ", kind.config_model))
        out += [(f"learners.NAME ({kind.name} reference) ", m) for m in kind.references]
        own = kind.experiment_fields
        if own is not None:   # then its sections' models (the guiding predictor's)
            out.append((f"({kind.name} experiments) ", own))
            out += [(f"{name} ({kind.name}) ", m) for name, f in own.model_fields.items()
                    for m in _models(f.annotation)]
    return out


def _models(annotation) -> list[type[pydantic.BaseModel]]:
    """The models a field's annotation holds (itself, or in a union)."""
    return [t for t in (*typing.get_args(annotation), annotation)
            if isinstance(t, type) and issubclass(t, pydantic.BaseModel)]


def leaf_fields(model: type[pydantic.BaseModel], seen: set | None = None, path: str = ""):
    """(dotted path, field) of every field of `model` that holds a value, not a model, walking
    into nested models once each (a model met again is left out); a top-level field of a kind's
    experiments that holds a model is listed itself, its model in a table of its own."""
    seen = set() if seen is None else seen
    if model in seen:
        return
    seen.add(model)
    section = model in {k.experiment_fields for k in tasks.all_kinds()}
    for name, f in model.model_fields.items():
        nested = _models(f.annotation)
        for t in nested if not section else ():
            yield from leaf_fields(t, seen, f"{path}{name}.")
        if (section or not nested) and name != "kind":
            yield f"{path}{name}", f


def type_name(annotation) -> str:
    """A field's type as a reader writes it: `int | list[int]`, `'sarsa' | 'q_learning'`."""
    origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    if origin is typing.Annotated:
        return type_name(args[0])
    if origin is typing.Literal:
        return " | ".join(repr(a) for a in args)
    if origin in (typing.Union, types.UnionType):
        return " | ".join(type_name(a) for a in args)
    if origin is not None:
        return f"{getattr(origin, '__name__', str(origin))}[{', '.join(map(type_name, args))}]"
    if annotation is type(None):
        return "None"
    if annotation is Strict:   # read through a kind's model: those are listed below
        return "model (below)"
    return getattr(annotation, "__name__", str(annotation).replace("typing.", ""))


def default_text(f) -> str:
    if f.is_required():
        return "required"
    value = f.default_factory() if f.default_factory is not None else f.default
    if value is None and "task kind's" in (f.description or ""):
        return "the task kind's"
    return f"`{value!r}`" if not isinstance(value, pydantic.BaseModel) else "its fields' defaults"


def unit_of(description: str) -> str:
    found = re.search(r"\[([A-Za-z][^\]\[]{0,29})\]", description)
    return found.group(1) if found else ""


def source_of(description: str) -> str:
    if "task kind's" in description:
        return "task kind"
    return next((s for s in SOURCES if s in description), "")


def _cell(text: str) -> str:
    return " ".join(text.split()).replace("|", "\\|")


def reference() -> str:
    """The reference page, Markdown."""
    lines = ["# Config reference", "",
             "Generated from the pydantic models by `python -m mlrl_cli.config_docs` (a test "
             "fails when this page and the models differ). How configs work: "
             "[configs.md](configs.md). Units in brackets; \"paper\", \"spec\" and \"choice\" "
             "say where a default comes from.", "",
             "## Defaults that depend on the task kind", "",
             "| kind | " + " | ".join(sorted({k for kind in tasks.all_kinds()
                                               for k in kind.defaults})) + " |",
             "|---|---|---|---|"]
    for kind in tasks.all_kinds():
        lines.append(f"| {kind.name} | " + " | ".join(f"{v:,}" for _, v in sorted(kind.defaults.items()))
                     + " |")
    seen: set = set()
    for where, model in roots():
        fields = list(leaf_fields(model, seen))
        if not fields:
            continue
        lines += ["", f"## {where}`{model.__name__}`", "", _cell(model.__doc__ or ""), "",
                  "| field | type | default | unit | source | description |",
                  "|---|---|---|---|---|---|"]
        for name, f in fields:
            text = f.description or ""
            lines.append(f"| `{name}` | `{_cell(type_name(f.annotation))}` | {_cell(default_text(f))} "
                         f"| {_cell(unit_of(text))} | {source_of(text)} | {_cell(text)} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":  # pragma: no cover
    print(reference(), end="")
