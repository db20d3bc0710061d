"""The shape of pysim.control (docs/control.md, "Structure"): the runtime imports neither its analysis nor the
truth environment, imports go one way, no module imports another's private names; tests/test_architecture.py checks
that no file cites documents outside the repository."""
from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

import pysim.control

RUNTIME = Path(pysim.control.__file__).parent


def _modules(folder: Path):
    return sorted(p for p in folder.rglob("*.py"))


def test_runtime_imports_neither_analysis_nor_environment(tmp_path):
    code = ("import sys, pysim.control; "
            "print(sorted(m for m in sys.modules if m.startswith(('pysim.environment', 'pysim.control.analysis'))))")
    # run outside the repository: its source folder would shadow the installed package (and its _core)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         cwd=tmp_path).stdout
    assert out.strip() == "[]", out


@pytest.mark.parametrize("path", _modules(RUNTIME), ids=lambda p: str(p.relative_to(RUNTIME)))
def test_no_private_names_across_modules_and_one_way_imports(path):
    tree = ast.parse(path.read_text())
    in_analysis = "analysis" in path.relative_to(RUNTIME).parts
    # Private attributes this module's own classes define: other objects of those classes may use them.
    own = {n.attr for n in ast.walk(tree) if isinstance(n, ast.Attribute) and isinstance(n.ctx, ast.Store)
           and isinstance(n.value, ast.Name) and n.value.id == "self"}
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            target = "." * node.level + (node.module or "")
            names = [a.name for a in node.names if a.name != "_core"]  # the C++ extension module
            assert not any(n.startswith("_") for n in names), f"{path.name} imports private {names} from {target}"
            if not in_analysis:
                assert "analysis" not in target and "environment" not in target, f"{path.name} imports {target}"
        if isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__"):
            base = node.value
            ok = (isinstance(base, ast.Name) and base.id in ("self", "cls")) or node.attr in own
            assert ok, f"{path.name}:{node.lineno}: reaches into {ast.unparse(node)}"
