"""The learner's rule is written once (issue 31): a TD update, a write into a layer's table or
its update counts, appears only in the compiled rule (core/kernels.py's td_update) and in the
numpy reference (core/learner.py's MLRL.update); every task's loop calls the compiled one."""
from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "mlrl_cli"

# where a table may be written by eq. 13: (module path, function)
ALLOWED = {("core/kernels.py", "td_update"), ("core/kernels.py", "td_update_traced"),
           ("core/learner.py", "update")}

# names a learner's tables go by, as a variable or an attribute: q, updates, a run's view of
# them (qr, nr), the memoryviews of older code (_q, _n) or anything ending so
TABLE_NAMES = {"q", "qr", "updates", "nr", "_q", "_n", "counts"}


def _base(node: ast.expr) -> str | None:
    """The name a subscript writes into: x[...] -> x, obj.x[...] -> x, x[r][...] -> x."""
    while isinstance(node, ast.Subscript):
        node = node.value
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        return node.attr
    return None


def _root(node: ast.expr) -> ast.expr:
    """The expression a subscript indexes at last: x[i][j] -> x, obj.x[i] -> obj.x."""
    while isinstance(node, ast.Subscript):
        node = node.value
    return node


def _reads_itself(target: ast.Subscript, value: ast.expr) -> bool:
    """Whether `value` reads the table `target` writes into (q[i] = q[i] + d)."""
    root = ast.dump(_root(target))
    return any(isinstance(n, ast.Subscript) and ast.dump(_root(n)) == root
               for n in ast.walk(value))


def _is_table(name: str | None) -> bool:
    return name is not None and (name in TABLE_NAMES or name.endswith(("_q", "_updates")))


def table_writes(source: str) -> list[tuple[int, str]]:
    """(line, enclosing function) of every update of a table's subscript: augmented
    (q[i] += d), or assigned from itself (q[i] = q[i] + d); a table set from elsewhere (its
    restore from a saved agent) is not an update."""
    tree = ast.parse(source)
    found = []

    def visit(node: ast.AST, function: str):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            function = node.name
        if isinstance(node, ast.AugAssign) and isinstance(node.target, ast.Subscript) \
                and _is_table(_base(node.target)):
            found.append((node.lineno, function))
        if isinstance(node, ast.Assign) and any(
                isinstance(t, ast.Subscript) and _is_table(_base(t)) and _reads_itself(t, node.value)
                for t in node.targets):
            found.append((node.lineno, function))
        for child in ast.iter_child_nodes(node):
            visit(child, function)

    visit(tree, "<module>")
    return found


def test_a_td_update_is_written_only_in_the_compiled_rule_and_the_reference():
    wrong, seen = [], set()
    for path in sorted(PACKAGE.rglob("*.py")):
        where = str(path.relative_to(PACKAGE))
        for line, function in table_writes(path.read_text()):
            if (where, function) in ALLOWED:
                seen.add((where, function))
            else:
                wrong.append(f"mlrl_cli/{where}:{line} ({function})")
    assert not wrong, "a TD update outside core/kernels.py and the numpy reference:\n" + \
        "\n".join(wrong)
    assert seen == ALLOWED      # and both are still there


def test_the_check_finds_a_loop_of_its_own():
    """The scan can tell: a task loop updating its tables itself is caught, in its forms."""
    source = (
        "def run_block(q, updates, cells, a, delta):\n"
        "    qr, nr = q[0], updates[0]\n"
        "    for j in range(2):\n"
        "        qr[cells[j], a] += 0.1 * delta\n"
        "        nr[cells[j], a] += 1\n"
        "class Agent:\n"
        "    def learn(self, i, delta):\n"
        "        self.learner.q[i] += delta\n"
        "        self._q[i] -= delta\n"
        "        total[i] += delta\n"
        "    def step(self, i, delta, saved):\n"
        "        self.q[i] = self.q[i] + delta\n"
        "        self.q[:] = saved.q\n")
    assert table_writes(source) == [(4, "run_block"), (5, "run_block"), (8, "learn"),
                                    (9, "learn"), (12, "step")]


def test_every_compiled_loop_calls_the_compiled_rule():
    """The capture and gymnasium loops and the one-run learner reach core/kernels.py."""
    for module in ("tasks/capture/kernel.py", "tasks/gymnasium/kernel.py", "core/single.py"):
        tree = ast.parse((PACKAGE / module).read_text())
        imported = {node.module for node in ast.walk(tree)
                    if isinstance(node, ast.ImportFrom) and node.module}
        imported |= {f"{node.module}.{a.name}" for node in ast.walk(tree)
                     if isinstance(node, ast.ImportFrom) and node.module for a in node.names}
        assert "mlrl_cli.core.kernels" in imported, module
