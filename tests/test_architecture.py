"""Dependencies point one way (docs/architecture.md#packages): the app composes the
controller core and the MAVLink layer; the core knows nothing of MAVLink or of ``sitl``;
``sitl`` uses only the shared modules below both (frames, config loader, mode numbers,
the core's pure pieces), never the MAVLink layer or the app. Checked on every import
statement of the source, including those inside functions."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
APP_SIDE = (
    "stwind_companion.app",
    "stwind_companion.mavlink",
    "stwind_companion.service",
    "stwind_companion.campaign",
    "stwind_companion.simulation",
    "stwind_companion.replay",
    "stwind_companion.cli",
    "stwind_companion.compare",
    "stwind_companion.bench",
)
RULES = {
    "stwind_companion/control": APP_SIDE + ("sitl", "pymavlink"),
    "stwind_companion/mavlink": ("stwind_companion.app", "stwind_companion.service", "sitl"),
    "sitl": APP_SIDE,
}


def imported_modules(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
            names.update(f"{node.module}.{alias.name}" for alias in node.names)
    return names


def _breaks(name: str, forbidden: tuple[str, ...]) -> bool:
    return any(name == f or name.startswith(f + ".") or name.startswith(f + "_") for f in forbidden)


@pytest.mark.parametrize("package", list(RULES))
def test_dependencies_point_one_way(package):
    found = []
    for path in sorted((REPO / package).rglob("*.py")):
        for name in sorted(imported_modules(path)):
            if _breaks(name, RULES[package]):
                found.append(f"{path.relative_to(REPO)} imports {name}")
    assert not found, "\n".join(found)


def test_the_check_sees_a_forbidden_import(tmp_path):
    module = tmp_path / "m.py"
    module.write_text("def f():\n    from stwind_companion.app.supervisor import Supervisor\n")
    assert any(_breaks(n, RULES["sitl"]) for n in imported_modules(module))


def test_tests_share_helper_modules_not_each_other():
    """What several test files need lives in a helper module beside them (real_sitl_harness,
    app_flight, ...): a test file imported by another would run its tests' module code twice."""
    found = [
        f"{path.name} imports {name}"
        for path in sorted((REPO / "tests").glob("*.py"))
        for name in sorted(imported_modules(path))
        if name.split(".")[0].startswith("test_")
    ]
    assert not found, "\n".join(found)
