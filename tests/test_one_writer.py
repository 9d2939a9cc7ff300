"""One atomic-write helper: only ``lerobot_xekbc/outputs.py`` renames files into place or makes
temporary files; every other module writes through it."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("lerobot_xekbc", "dataset_builders", "lerobot_policy_xekbc")
HELPER = ROOT / "lerobot_xekbc" / "outputs.py"
MOVES = {("os", "rename"), ("os", "replace"), ("os", "renames"), ("shutil", "move")}
TEMPORARY = {"tempfile"}


def _violations(path: Path) -> list[str]:
    """Calls that move files into place (os.rename/replace, shutil.move, ``<path>.rename``) and
    imports of tempfile, as 'file:line what'."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    found = []
    for node in ast.walk(tree):
        where = (
            f"{path.relative_to(ROOT) if path.is_relative_to(ROOT) else path}:{getattr(node, 'lineno', 0)}"
        )
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute):
            owner = node.func.value.id if isinstance(node.func.value, ast.Name) else None
            if (owner, node.func.attr) in MOVES or node.func.attr == "rename":
                found.append(f"{where} {owner or '<path>'}.{node.func.attr}()")
        elif isinstance(node, ast.Import):
            found += [f"{where} import {a.name}" for a in node.names if a.name.split(".")[0] in TEMPORARY]
        elif isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] in TEMPORARY:
            found.append(f"{where} from {node.module} import ...")
    return found


def test_only_the_outputs_module_moves_files_into_place() -> None:
    files = [f for package in PACKAGES for f in sorted((ROOT / package).rglob("*.py")) if f != HELPER]
    assert len(files) > 50
    assert [v for f in files for v in _violations(f)] == []
    assert any("os.rename()" in v for v in _violations(HELPER))  # the check sees the helper's own moves


def test_the_check_sees_each_kind_of_move(tmp_path: Path) -> None:
    planted = tmp_path / "writer.py"
    planted.write_text(
        "import os, shutil\nimport tempfile\nfrom pathlib import Path\n\n"
        "def f(a, b):\n    os.replace(a, b)\n    shutil.move(a, b)\n    Path(a).rename(b)\n",
        encoding="utf-8",
    )
    found = sorted(v.split(" ", 1)[1] for v in _violations(planted))
    assert found == ["<path>.rename()", "import tempfile", "os.replace()", "shutil.move()"]
