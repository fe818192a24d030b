"""Every user-facing number lives in a config model with its unit, default and source."""
from __future__ import annotations

import pydantic
import pytest

from mlrl_cli import config, tasks
from mlrl_cli.core import spec

# the experiment's and the learner's models, and every task kind's (its task, references, sections)
ROOTS = (config.ExperimentConfig, config.SweepConfig, spec.TDLearnerConfig, spec.LayerSpec,
         *(m for k in tasks.all_kinds()
           for m in (k.config_model, *k.references, *k.sections.values())))


def _leaf_fields():
    seen, out = set(), []

    def walk(model, path):
        if model in seen:
            return
        seen.add(model)
        for name, f in model.model_fields.items():
            nested = [t for t in getattr(f.annotation, "__args__", ()) + (f.annotation,)
                      if isinstance(t, type) and issubclass(t, pydantic.BaseModel)]
            for t in nested:
                walk(t, f"{path}.{name}")
            if not nested and name != "kind":
                out.append((f"{path}.{name}", f))

    for root in ROOTS:
        walk(root, root.__name__)
    return out


@pytest.mark.parametrize("where,field", _leaf_fields(), ids=lambda x: x if isinstance(x, str) else "")
def test_field_has_description_default_and_source(where, field):
    text = field.description or ""
    assert len(text) > 10, f"{where}: no description"
    if not field.is_required():
        assert "efault" in text, f"{where}: the description does not give the default"
        assert any(s in text for s in ("paper", "choice", "spec", "the base", "all of them")), \
            f"{where}: the description does not give the default's source"
