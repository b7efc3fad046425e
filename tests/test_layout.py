"""The house rules of the package layout (docs/dev/architecture.md), checked on the source.

- every package module has at most 400 lines, and so has every script and the scripts' shared
  parts (``scripts/benchlib``: the scripts stay thin entry points);
- imports flow one way: no room imports a room on a higher floor;
- no import cycles between the package's modules (module level imports);
- test modules have unique file names (the test directories are not packages: pytest imports
  each test file by its base name, and a second one of the same name fails to collect).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "safe_deepc_gym"
MAX_LINES = 400

#: Floor of each room (a room may import rooms on its own floor or below).
FLOORS: dict[str, int] = {
    "_typing": 0, "_linalg": 0, "_threads": 0, "_moved": 0, "_progress": 0, "_jit": 0,
    "geometry": 1, "dynamics": 1, "data": 1,
    "scenes": 2,
    "envs": 3, "planning": 3,
    "control": 4,
    "baselines": 5, "wrappers": 5,
    "experiments": 6,
    "cli": 7, "__main__": 7, "__init__": 7,
}

#: Rooms on the same floor that must not import each other.
SIBLINGS_APART = {("envs", "planning"), ("planning", "envs"), ("baselines", "wrappers"),
                  ("wrappers", "baselines")}


def _modules() -> list[Path]:
    return sorted(p for p in PKG.rglob("*.py") if "__pycache__" not in p.parts)


def _room(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def _module_name(path: Path) -> str:
    rel = path.relative_to(PKG.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _imports(path: Path, *, module_level_only: bool = False) -> set[str]:
    """Absolute names of the package modules ``path`` imports."""
    tree = ast.parse(path.read_text())
    name = _module_name(path)
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    nodes = tree.body if module_level_only else list(_walk_runtime(tree))
    out: set[str] = set()
    for node in nodes:
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.startswith("safe_deepc_gym")}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            if mod.startswith("safe_deepc_gym"):
                out.add(mod)
                out |= {f"{mod}.{a.name}" for a in node.names}
    return out


def _walk_runtime(node: ast.AST) -> list[ast.AST]:
    """All nodes below ``node`` except those under ``if TYPE_CHECKING:`` (not run)."""
    out: list[ast.AST] = []
    for child in ast.iter_child_nodes(node):
        if isinstance(child, ast.If) and getattr(child.test, "id", None) == "TYPE_CHECKING":
            out.extend(n for c in child.orelse for n in [c, *_walk_runtime(c)])
            continue
        out.append(child)
        out.extend(_walk_runtime(child))
    return out


def test_module_sizes() -> None:
    too_long = {str(p.relative_to(PKG)): n for p in _modules()
                if (n := len(p.read_text().splitlines())) > MAX_LINES}
    assert not too_long, f"modules over {MAX_LINES} lines: {too_long}"


def test_script_sizes() -> None:
    scripts = PKG.parent / "scripts"
    too_long = {str(p.relative_to(scripts)): n for p in sorted(scripts.rglob("*.py"))
                if "__pycache__" not in p.parts
                and (n := len(p.read_text().splitlines())) > MAX_LINES}
    assert not too_long, f"scripts over {MAX_LINES} lines: {too_long}"


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PKG)))
def test_imports_flow_down(path: Path) -> None:
    room = _room(_module_name(path))
    floor = FLOORS[room]
    bad = []
    for target in _imports(path):
        troom = _room(target)
        if troom == room or troom not in FLOORS:
            continue
        if FLOORS[troom] > floor or (room, troom) in SIBLINGS_APART:
            bad.append(target)
    assert not bad, f"{room} (floor {floor}) imports upward: {sorted(bad)}"


def test_no_import_cycles() -> None:
    names = {_module_name(p): p for p in _modules()}
    graph = {}
    for name, path in names.items():
        deps = set()
        for t in _imports(path):
            while t and t not in names:
                t = t.rsplit(".", 1)[0] if "." in t else ""
            if t and t != name and not name.startswith(t + ".") and t != "safe_deepc_gym":
                deps.add(t)
        graph[name] = deps
    state: dict[str, int] = {}
    cycle: list[str] = []

    def visit(n: str, stack: list[str]) -> bool:
        state[n] = 1
        for m in graph[n]:
            if state.get(m) == 1:
                cycle.extend(stack[stack.index(m):] + [m] if m in stack else [n, m])
                return True
            if m not in state and visit(m, stack + [m]):
                return True
        state[n] = 2
        return False

    for n in graph:
        if n not in state and visit(n, [n]):
            break
    assert not cycle, f"import cycle: {' -> '.join(cycle)}"


def test_test_module_names_are_unique() -> None:
    names: dict[str, list[str]] = {}
    for f in sorted(PKG.parent.joinpath("tests").rglob("*.py")):
        if f.name != "conftest.py" and f.name != "__init__.py":
            names.setdefault(f.name, []).append(str(f.relative_to(PKG.parent)))
    twice = {k: v for k, v in names.items() if len(v) > 1}
    assert not twice, f"test modules with the same file name (rename one of each): {twice}"
