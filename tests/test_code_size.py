"""Size limits that keep the code readable (issue 27): no module of react_cosim/, vehicle/ or rsu/
over 400 lines, no function over 80 lines, and the 90th percentile of function lengths at most
25 lines. Plain ``ast``: a function's length runs from its ``def`` line (decorators excluded) to its
last line, nested functions counted in their own right as well as inside their parent."""
import ast
import math
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("react_cosim", "vehicle", "rsu")
MAX_MODULE_LINES = 400
MAX_FUNCTION_LINES = 80
MAX_P90_FUNCTION_LINES = 25


def _modules() -> list[Path]:
    return sorted(p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py") if "__pycache__" not in p.parts)


def _rel(path: Path) -> str:
    return path.relative_to(ROOT).as_posix()


def module_lines() -> dict[str, int]:
    """Lines per module (the file's line count)."""
    return {_rel(p): len(p.read_text(encoding="utf-8").splitlines()) for p in _modules()}


def function_lines() -> dict[str, int]:
    """Lines per function and method, ``path:qualname`` -> lines."""
    out = {}
    for path in _modules():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))

        def visit(node, prefix):
            for child in ast.iter_child_nodes(node):
                if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    name = f"{prefix}{child.name}"
                    out[f"{_rel(path)}:{name}:{child.lineno}"] = child.end_lineno - child.lineno + 1
                    visit(child, f"{name}.")
                elif isinstance(child, ast.ClassDef):
                    visit(child, f"{prefix}{child.name}.")
                else:
                    visit(child, prefix)

        visit(tree, "")
    return out


def p90(values: list[int]) -> int:
    """The 90th percentile, nearest rank (the smallest value at or above 90% of the values)."""
    ordered = sorted(values)
    return ordered[max(0, math.ceil(0.9 * len(ordered)) - 1)]


def _figures(mods: dict[str, int], funcs: dict[str, int]) -> str:
    top_m = sorted(mods.items(), key=lambda kv: -kv[1])[:8]
    top_f = sorted(funcs.items(), key=lambda kv: -kv[1])[:8]
    return (f"\n{len(mods)} modules, largest {max(mods.values())} lines; {len(funcs)} functions, longest "
            f"{max(funcs.values())} lines, p90 {p90(list(funcs.values()))} lines\nlargest modules: "
            + ", ".join(f"{k} {v}" for k, v in top_m) + "\nlongest functions: " + ", ".join(f"{k} {v}" for k, v in top_f))


def test_no_module_over_the_limit():
    mods = module_lines()
    over = {k: v for k, v in mods.items() if v > MAX_MODULE_LINES}
    assert not over, f"modules over {MAX_MODULE_LINES} lines: {over}" + _figures(mods, function_lines())


def test_no_function_over_the_limit():
    funcs = function_lines()
    over = {k: v for k, v in funcs.items() if v > MAX_FUNCTION_LINES}
    assert not over, f"functions over {MAX_FUNCTION_LINES} lines: {over}" + _figures(module_lines(), funcs)


def test_function_length_p90():
    funcs = function_lines()
    assert p90(list(funcs.values())) <= MAX_P90_FUNCTION_LINES, _figures(module_lines(), funcs)
