"""Parameters travel by name (STYLE.md): no function of mlrl_cli/ takes more than MAX_PARAMETERS;
more are a record (a named tuple, a structured array, a dataclass) passed as one."""
from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "mlrl_cli"
MAX_PARAMETERS = 12
EXEMPT: set[str] = set()


def parameters(node: ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda) -> int:
    """Every parameter a function declares: positional, keyword-only, *args and **kwargs (self
    included)."""
    a = node.args
    return (len(a.posonlyargs) + len(a.args) + len(a.kwonlyargs) + (a.vararg is not None)
            + (a.kwarg is not None))


def too_many(source: str, name: str) -> list[str]:
    return [f"{name}:{node.lineno}: {getattr(node, 'name', 'lambda')} takes {parameters(node)}"
            for node in ast.walk(ast.parse(source))
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
            and parameters(node) > MAX_PARAMETERS]


def test_no_function_takes_more_than_twelve_parameters():
    files = sorted(PACKAGE.rglob("*.py"))
    assert len(files) > 50
    found = [hit for path in files if path.relative_to(PACKAGE).as_posix() not in EXEMPT
             for hit in too_many(path.read_text(), str(path.relative_to(PACKAGE.parent)))]
    assert not found, "\n".join(found)


def test_the_exempt_files_exist():
    """An exemption outliving its file would hide nothing and say something false."""
    for name in EXEMPT:
        assert (PACKAGE / name).is_file(), name


def test_the_check_counts_every_kind_of_parameter():
    source = ("def ok(a, b, c, d, e, f, g, h, i, j, k, l): pass\n"
              "def positional(a, b, c, d, e, f, g, h, i, j, k, l, m): pass\n"
              "class C:\n    def method(self, a, b, c, d, e, f, g, h, i, j, k, *, l): pass\n"
              "def star(a, b, c, d, e, f, g, h, i, j, k, /, *args, **kwargs): pass\n"
              "inline = lambda a, b, c, d, e, f, g, h, i, j, k, l, m: None\n")
    assert sorted(hit.split(": ")[1] for hit in too_many(source, "x.py")) == [
        "lambda takes 13", "method takes 13", "positional takes 13", "star takes 13"]
