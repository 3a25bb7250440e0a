"""The core never imports GUI or GL packages; only hairsketch.app may. The lower floors never
import the upper ones (docs/ARCHITECTURE.md)."""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

GUI = ("dearpygui", "moderngl", "glfw")
PKG = Path(__file__).resolve().parents[1] / "hairsketch"


def _modules(path: Path) -> set[str]:
    """Every module ``path`` imports (absolute, at the top or inside a function), dotted;
    ``from hairsketch import x`` counts as ``hairsketch.x`` when ``x`` is a module."""
    tree = ast.parse(path.read_text(), filename=str(path))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            sub = [f"hairsketch.{a.name}" for a in node.names if _is_module(a.name)]
            names.update(sub if node.module == "hairsketch" and sub else [node.module])
    return names


def _imports(path: Path) -> set[str]:
    """The top-level packages ``path`` imports."""
    return {m.split(".")[0] for m in _modules(path)}


@pytest.mark.parametrize(
    "path",
    [p for p in sorted(PKG.rglob("*.py")) if "app" not in p.relative_to(PKG).parts],
    ids=lambda p: str(p.relative_to(PKG)),
)
def test_core_module_has_no_gui_import(path):
    bad = _imports(path) & set(GUI)
    assert not bad, f"{path.relative_to(PKG)} imports {sorted(bad)}"


def test_importing_every_core_module_loads_no_gui_package():
    mods = [
        ".".join(p.relative_to(PKG.parent).with_suffix("").parts)
        for p in sorted(PKG.rglob("*.py"))
        if "app" not in p.relative_to(PKG).parts and p.name != "__main__.py"
    ]
    code = (
        "import importlib, sys\n"
        f"for m in {mods!r}: importlib.import_module(m)\n"
        f"bad = [g for g in {GUI!r} if g in sys.modules]\n"
        "print(bad); sys.exit(1 if bad else 0)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


#: The floors, bottom up: a module may import its own floor's package and the floors below it.
FLOORS = (
    ("__init__", "limits", "fileio", "safe_npz", "progress"),
    ("core",),
    ("strands",),
    ("models",),
    ("dataset",),
    ("pipeline",),
    ("training",),
    ("tools",),
    ("session",),
    ("eval",),
    ("app",),
    ("cli",),
    ("__main__",),
)
RANK = {unit: i for i, floor in enumerate(FLOORS) for unit in floor}


def _unit(parts: tuple[str, ...]) -> str:
    """The floor's unit of a module path under hairsketch: its subpackage or top-level module."""
    return parts[0] if parts else "__init__"


def _hairsketch_imports(path: Path) -> set[tuple[str, ...]]:
    """Every hairsketch module ``path`` imports, as its parts after ``hairsketch``."""
    return {tuple(m.split(".")[1:]) for m in _modules(path) if m.split(".")[0] == "hairsketch"}


def _is_module(name: str) -> bool:
    return (PKG / name).is_dir() or (PKG / f"{name}.py").is_file()


def test_every_module_has_a_floor():
    units = {_unit(p.relative_to(PKG).with_suffix("").parts) for p in PKG.rglob("*.py")}
    assert units <= set(RANK), f"modules on no floor: {sorted(units - set(RANK))}"


@pytest.mark.parametrize("path", sorted(PKG.rglob("*.py")), ids=lambda p: str(p.relative_to(PKG)))
def test_no_module_imports_a_floor_above_its_own(path):
    here = _unit(path.relative_to(PKG).with_suffix("").parts)
    up = sorted(
        ".".join(("hairsketch", *m)) for m in _hairsketch_imports(path) if RANK[_unit(m)] > RANK[here]
    )
    assert not up, f"{path.relative_to(PKG)} (floor {here}) imports the floors above it: {up}"
