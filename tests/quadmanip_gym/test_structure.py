"""Issue 30's house rules, read from the source: imports go one way between rooms (lazy and type-checking
imports count too), no module is over 300 lines, and no function outside the kernels is over 60 lines or
takes more than 8 parameters."""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("controllers", "quadmanip_gym", "agents")
# The rooms, lowest first: a module may import from its own room and the rooms before it, never after.
ROOMS = ("controllers", "quadmanip_gym.top", "quadmanip_gym.sim", "quadmanip_gym.viz", "quadmanip_gym.envs",
         "quadmanip_gym.experiments", "quadmanip_gym.tools", "agents")


def modules() -> dict[str, Path]:
    out = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


def room(module: str) -> str:
    parts = module.split(".")
    if parts[0] != "quadmanip_gym":
        return parts[0]
    return f"quadmanip_gym.{parts[1]}" if len(parts) > 1 and f"quadmanip_gym.{parts[1]}" in ROOMS else "quadmanip_gym.top"


def imports(module: str, path: Path, known: dict) -> set[str]:
    """Every project module `module` imports anywhere in its file (a `from package import name` of a
    submodule counts as that submodule)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
        else:
            continue
        found |= {n for n in names if n in known and n != module}
    return found


GRAPH = {m: imports(m, p, modules()) for m, p in modules().items()}


def test_no_module_imports_from_a_room_above_its_own():
    upward = [(m, i) for m, deps in GRAPH.items() for i in deps if ROOMS.index(room(i)) > ROOMS.index(room(m))]
    assert not upward, upward


def test_no_import_cycles():
    """Depth-first search over the import graph (a package's __init__ importing its own modules is no cycle)."""
    state, cycles = {}, []

    def visit(m, stack):
        state[m] = "open"
        for i in sorted(GRAPH[m]):
            if m.startswith(i + ".") or i.startswith(m + "."):  # a package and its own modules
                continue
            if state.get(i) == "open":
                cycles.append(stack[stack.index(i):] + [i] if i in stack else [m, i])
            elif i not in state:
                visit(i, stack + [i])
        state[m] = "done"

    for m in sorted(GRAPH):
        if m not in state:
            visit(m, [m])
    assert not cycles, cycles


@pytest.mark.parametrize("module", sorted(modules()))
def test_modules_and_functions_stay_small(module):
    path = modules()[module]
    text = path.read_text()
    assert len(text.splitlines()) <= 300, f"{path}: {len(text.splitlines())} lines"
    if ".kernels" in module:  # numba kernels take flat arrays and run long by design (controllers/kernels)
        return
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            a = node.args
            params = [x for x in a.posonlyargs + a.args + a.kwonlyargs if x.arg not in ("self", "cls")]
            count = len(params) + (a.vararg is not None) + (a.kwarg is not None)
            assert count <= 8, f"{path}:{node.lineno} {node.name} takes {count} parameters"
            assert node.end_lineno - node.lineno < 60, f"{path}:{node.lineno} {node.name} is over 60 lines"
