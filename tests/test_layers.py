"""The packages form layers that only look down (docs/architecture.md): every import, at module or
function level, goes to the importer's own package or to a package in a lower layer."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("lerobot_xekbc", "dataset_builders", "lerobot_policy_xekbc", "lerobot_robot_xekbc")

# Bottom first. A unit is a package or module; the units of one layer are peers and do not import
# each other. The root package ``lerobot_xekbc`` stands for its own ``__init__`` only.
LAYERS: tuple[tuple[str, ...], ...] = (
    ("lerobot_xekbc", "lerobot_xekbc.errors"),
    (
        "lerobot_xekbc.validation",
        "lerobot_xekbc.outputs",
        "lerobot_xekbc.resources",
        "lerobot_xekbc.video_backend",
    ),
    ("lerobot_xekbc.skeleton",),
    ("lerobot_xekbc.kinematics",),
    ("lerobot_xekbc.viz",),
    ("lerobot_xekbc.demonstration",),
    ("lerobot_xekbc.retarget",),
    ("lerobot_xekbc.ebm", "lerobot_xekbc.datasets"),
    ("dataset_builders", "lerobot_xekbc.embodiment", "lerobot_xekbc.policy"),
    ("lerobot_xekbc.sim",),
    ("lerobot_xekbc.envs", "lerobot_robot_xekbc"),
    ("lerobot_xekbc.cli", "lerobot_policy_xekbc"),
)
LAYER_OF = {unit: rank for rank, units in enumerate(LAYERS) for unit in units}


def module_name(path: Path) -> str:
    """Dotted name of a source file under ROOT (a package's ``__init__`` is the package)."""
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def tree_sources() -> dict[str, tuple[str, bool]]:
    """Every module of the project's packages: name -> (source, is a package)."""
    return {
        module_name(path): (path.read_text(encoding="utf-8"), path.name == "__init__.py")
        for package in PACKAGES
        for path in sorted((ROOT / package).rglob("*.py"))
    }


def unit_of(module: str) -> str | None:
    """The layered unit a module belongs to (longest prefix; the bare root only for itself)."""
    if module in LAYER_OF:
        return module
    parts = module.split(".")
    for end in range(len(parts) - 1, 1, -1):
        if ".".join(parts[:end]) in LAYER_OF:
            return ".".join(parts[:end])
    return parts[0] if parts[0] in LAYER_OF and parts[0] != "lerobot_xekbc" else None


def imported_modules(module: str, source: str, is_package: bool, known: set[str]) -> list[tuple[str, int]]:
    """(module, line) of every import in ``source``, anywhere in the file, relative ones resolved."""
    package = module if is_package else module.rpartition(".")[0]
    found: dict[tuple[str, int], None] = {}
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found |= {(alias.name, node.lineno): None for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            for alias in node.names:
                child = f"{base}.{alias.name}"
                found[(child if child in known else base, node.lineno)] = None
    return list(found)


def violations(module: str, source: str, is_package: bool, known: set[str]) -> list[str]:
    """One line per import of ``module`` that goes up or sideways to a peer."""
    unit = unit_of(module)
    if unit is None:
        return [f"{module}: belongs to no layer; add its package to LAYERS"]
    found = []
    for target, line in imported_modules(module, source, is_package, known):
        if target.split(".")[0] not in PACKAGES:
            continue
        other = unit_of(target)
        if other is None:
            found.append(f"{module}:{line} imports {target}, which belongs to no layer")
        elif other != unit and LAYER_OF[other] >= LAYER_OF[unit]:
            where = "a peer" if LAYER_OF[other] == LAYER_OF[unit] else "a higher layer"
            found.append(f"{module}:{line} imports {target} ({where}: {other})")
    return found


def tree_violations(sources: dict[str, tuple[str, bool]]) -> list[str]:
    """Violations over a whole set of modules."""
    known = set(sources)
    return [v for name, (text, package) in sources.items() for v in violations(name, text, package, known)]


SOURCES = tree_sources()
MODULES = sorted(SOURCES)


def test_every_import_looks_down() -> None:
    assert tree_violations(SOURCES) == []


def test_every_layer_names_a_package_or_module_that_exists() -> None:
    for unit in LAYER_OF:
        assert unit in SOURCES, unit


def test_a_planted_function_level_upward_import_is_caught() -> None:
    planted = dict(SOURCES)
    text, package = planted["lerobot_xekbc.skeleton.body25"]
    planted["lerobot_xekbc.skeleton.body25"] = (
        text + "\n\ndef _planted():\n    from lerobot_xekbc.sim.rollout import run_rollout\n",
        package,
    )
    found = tree_violations(planted)
    assert len(found) == 1
    assert found[0].startswith("lerobot_xekbc.skeleton.body25:") and "lerobot_xekbc.sim.rollout" in found[0]


def test_a_planted_relative_import_of_a_peer_is_caught() -> None:
    planted = dict(SOURCES)
    text, package = planted["lerobot_xekbc.policy"]
    planted["lerobot_xekbc.policy"] = (text + "\nfrom ..embodiment import model\n", package)
    found = tree_violations(planted)
    assert found == [
        f"lerobot_xekbc.policy:{len(text.splitlines()) + 2} imports lerobot_xekbc.embodiment.model "
        "(a peer: lerobot_xekbc.embodiment)"
    ]


def test_a_module_outside_every_layer_is_reported() -> None:
    assert violations("lerobot_xekbc.newstage", "", False, set(SOURCES)) == [
        "lerobot_xekbc.newstage: belongs to no layer; add its package to LAYERS"
    ]


@settings(max_examples=200, deadline=None)
@given(st.sampled_from(MODULES), st.sampled_from(MODULES), st.booleans())
def test_a_planted_import_is_refused_exactly_when_it_does_not_look_down(
    importer: str, target: str, nested: bool
) -> None:
    text, package = SOURCES[importer]
    statement = f"import {target}"
    planted = text + (f"\n\ndef _planted():\n    {statement}\n" if nested else f"\n{statement}\n")
    before = violations(importer, text, package, set(SOURCES))
    after = violations(importer, planted, package, set(SOURCES))
    mine, theirs = unit_of(importer), unit_of(target)
    allowed = mine == theirs or LAYER_OF[theirs] < LAYER_OF[mine]
    assert len(after) == len(before) + (0 if allowed else 1)


def test_the_architecture_doc_draws_these_layers() -> None:
    """docs/architecture.md's layer table lists the same units, in the same order, top first."""
    doc = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    rows = re.findall(r"^\| (\d+) \| ([^|]+) \|", doc, flags=re.MULTILINE)
    drawn = {int(rank): tuple(re.findall(r"`([\w.]+)`", units)) for rank, units in rows}
    assert drawn == dict(enumerate(LAYERS))


@pytest.mark.parametrize("module", ["lerobot_xekbc.skeleton.body25", "lerobot_xekbc.cli.main"])
def test_imports_are_found_at_every_level(module: str) -> None:
    text, package = SOURCES[module]
    nested = "class A:\n    def f(self):\n        if True:\n            import lerobot_xekbc.errors\n"
    found = imported_modules(module, text + "\n" + nested, package, set(SOURCES))
    assert ("lerobot_xekbc.errors", len(text.splitlines()) + 5) in found
