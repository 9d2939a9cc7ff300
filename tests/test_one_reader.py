"""One dataset reader: only ``lerobot_xekbc/datasets/reader.py`` opens a dataset's files or builds
LeRobot's reading classes; every other module reads through it."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = ("lerobot_xekbc", "dataset_builders", "lerobot_policy_xekbc", "benchmarks")
READER = ROOT / "lerobot_xekbc" / "datasets" / "reader.py"
FILE_NAMES = ("parquet", "info.json", "xekbc.json", "stats.json", "episodes.jsonl")
CLASSES = {"LeRobotDataset", "LeRobotDatasetMetadata"}


def _docstrings(tree: ast.AST) -> set[int]:
    """ids of the constant nodes that are docstrings (named in prose, not opened)."""
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                found.add(id(body[0].value))
    return found


def _violations(path: Path) -> list[str]:
    """Path strings naming a dataset file, pyarrow's parquet reader, and calls of LeRobot's dataset
    classes themselves (``LeRobotDataset.create`` writes a new dataset and is allowed)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    docstrings = _docstrings(tree)
    where = path.relative_to(ROOT) if path.is_relative_to(ROOT) else path
    found = []
    for node in ast.walk(tree):
        line = f"{where}:{getattr(node, 'lineno', 0)}"
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docstrings:
            text = node.value
            found += [f"{line} '{name}'" for name in FILE_NAMES if name in text and " " not in text.strip()]
        elif isinstance(node, ast.Import):
            found += [f"{line} import {a.name}" for a in node.names if a.name.startswith("pyarrow.parquet")]
        elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("pyarrow"):
            if node.module == "pyarrow.parquet" or any(a.name == "parquet" for a in node.names):
                found.append(f"{line} from {node.module} import ...")
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in CLASSES:
            found.append(f"{line} {node.func.id}()")
    return found


def test_only_the_reader_opens_dataset_files() -> None:
    files = [f for folder in FOLDERS for f in sorted((ROOT / folder).rglob("*.py")) if f != READER]
    assert len(files) > 50
    assert [v for f in files for v in _violations(f)] == []
    reader = _violations(READER)
    assert any("'info.json'" in v for v in reader) and any("LeRobotDataset()" in v for v in reader)


def test_the_check_sees_each_kind_of_read(tmp_path: Path) -> None:
    planted = tmp_path / "sneaky.py"
    planted.write_text(
        '"""Reads meta/info.json, in prose only."""\n'
        "import json\nimport pyarrow.parquet as pq\nfrom lerobot.datasets.lerobot_dataset import LeRobotDataset\n\n"
        "def f(root):\n"
        '    """Globs data/*/*.parquet (prose)."""\n'
        '    json.loads((root / "meta" / "info.json").read_text())\n'
        '    files = sorted(root.glob("data/*/*.parquet"))\n'
        '    LeRobotDataset.create("a/b", 30, {}, root=root)\n'
        '    return LeRobotDataset("a/b", root=root), "a message naming meta/xekbc.json in words"\n',
        encoding="utf-8",
    )
    found = sorted(v.split(" ", 1)[1] for v in _violations(planted))
    assert found == ["'info.json'", "'parquet'", "LeRobotDataset()", "import pyarrow.parquet"]
