"""The package keeps its shape: no module over 450 lines, no function over 50 lines of code
(its docstring not counted: the public API's numpydoc docstrings are long on purpose)."""

import ast
from pathlib import Path

import hovercraft_codegen

PACKAGE = Path(hovercraft_codegen.__file__).parent
MODULE_LINES, FUNCTION_LINES = 450, 50


def _code_lines(node: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    lines = node.end_lineno - node.lineno + 1
    first = node.body[0]
    if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) and \
            isinstance(first.value.value, str):
        lines -= first.end_lineno - first.lineno + 1
    return lines


def long_parts(root: Path = PACKAGE) -> list[str]:
    """Every module and function over its limit, as "path: what (lines)"."""
    found = []
    for path in sorted(root.rglob("*.py")):
        text = path.read_text()
        if len(text.splitlines()) > MODULE_LINES:
            found.append(f"{path.relative_to(root)}: module ({len(text.splitlines())})")
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and \
                    _code_lines(node) > FUNCTION_LINES:
                found.append(f"{path.relative_to(root)}: {node.name} ({_code_lines(node)})")
    return found


def test_no_module_or_function_is_over_its_limit():
    assert long_parts() == []


def test_the_check_sees_a_long_function_and_a_long_module(tmp_path):
    body = "\n".join(f"    x{i} = {i}" for i in range(FUNCTION_LINES))
    (tmp_path / "long.py").write_text(f'def f():\n    """Doc."""\n{body}\n')
    (tmp_path / "short.py").write_text(f'def f():\n    """Doc."""\n{body[:-len("    x49 = 49")]}\n')
    (tmp_path / "big.py").write_text("x = 1\n" * (MODULE_LINES + 1))
    assert long_parts(tmp_path) == ["big.py: module (451)", "long.py: f (51)"]
