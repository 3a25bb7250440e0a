"""The core never imports GUI or GL packages; only hairsketch.app may."""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

GUI = ("dearpygui", "moderngl", "glfw")
PKG = Path(__file__).resolve().parents[1] / "hairsketch"


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module.split(".")[0])
    return names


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
