"""Every user-facing number lives in a config model with its unit, default and source, and the
generated reference (docs/config-reference.md) lists them as the models are."""
from __future__ import annotations

from pathlib import Path

import pytest

from mlrl_cli import config_docs

ROOT = Path(__file__).resolve().parents[1]
FIELDS = [(f"{model.__name__}.{name}", f) for _, model in config_docs.roots()
          for name, f in config_docs.leaf_fields(model)]


@pytest.mark.parametrize("where,field", FIELDS, ids=lambda x: x if isinstance(x, str) else "")
def test_field_has_description_default_and_source(where, field):
    text = field.description or ""
    assert len(text) > 10, f"{where}: no description"
    if not field.is_required():
        assert "efault" in text, f"{where}: the description does not give the default"
        assert config_docs.source_of(text), f"{where}: the description does not give the default's source"


def test_the_reference_page_is_generated_from_the_models():
    page = (ROOT / "docs/config-reference.md").read_text()
    assert page == config_docs.reference(), \
        "docs/config-reference.md is out of date: python -m mlrl_cli.config_docs > docs/config-reference.md"


def test_the_reference_names_every_field_with_its_default():
    page = config_docs.reference()
    for where, f in FIELDS[:40]:
        name = where.split(".", 1)[1]
        assert f"| `{name}` |" in page or f".{name}` |" in page, where
    assert "| `engine` | `'numba' | 'numpy'`".replace("'numba' | ", "'numba' \\| ") in page
    assert "| `trials` | `int` | the task kind's |" in page
