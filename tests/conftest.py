"""Markers and fixtures shared by the suite.

Markers (``pytest -m NAME``):
- ``real_sitl``: flies the real ArduCopter SITL binary (found by ``$STWIND_ARDUCOPTER``,
  else ``../shared/arducopter-sitl/arducopter`` beside the repository); skipped, with the
  reason, where the binary or a private network namespace is not available.
- ``slow``: the long tiers: every ``real_sitl`` test and the fake's longest flights.
  Plain ``pytest`` skips them (the quick tier, a few minutes); ``pytest --slow`` runs
  everything (the README's test command and CI), ``-m EXPR`` selects by marker as usual.
- ``mavproxy``: drives MAVProxy, the ground station (skips where it is not installed).

Free-running autopilots (the real one always, the fake where a test cuts a link in wall
time) fly at a speed-up scaled to the CPU the host gives (tests/pacing.py), so a loaded
host slows the suite down instead of failing it.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))

from pacing import describe as describe_pace  # noqa: E402
from pacing import paced  # noqa: E402

from sitl.ardupilot import ArduCopterSitl, SitlUnavailable, find_arducopter, private_network_namespace  # noqa: E402

SHARED_BINARY = REPO.parent / "shared" / "arducopter-sitl" / "arducopter"
REAL_SITL_SPEEDUP = paced(float(os.environ.get("STWIND_SITL_SPEEDUP", "5")))
"""Vehicle seconds per wall second for the real firmware (5 keeps up on 2 idle cores;
less on a loaded host, tests/pacing.py)."""


def pytest_addoption(parser):
    parser.addoption(
        "--slow", action="store_true", help="also run the slow tiers (the real firmware, the longest fake flights)"
    )


def pytest_configure(config):
    config.addinivalue_line("markers", "real_sitl: flies the real ArduCopter SITL binary (skips where absent)")
    config.addinivalue_line("markers", "slow: a long tier, run with --slow (every real_sitl test is one)")
    config.addinivalue_line(
        "markers", "mavproxy: drives MAVProxy, the ground station (skips where it is not installed)"
    )


def pytest_terminal_summary(terminalreporter):
    terminalreporter.write_line(describe_pace())


def pytest_collection_modifyitems(config, items):
    for item in items:
        if "real_sitl" in item.keywords:
            item.add_marker(pytest.mark.slow)
    if config.getoption("--slow") or config.getoption("markexpr"):
        return  # everything, or what the marker expression selects
    skip = pytest.mark.skip(reason="slow tier: run with --slow (the README's test command does)")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)


@pytest.fixture(scope="session")
def arducopter_binary() -> Path:
    try:
        return find_arducopter(fallbacks=(SHARED_BINARY,))
    except SitlUnavailable as exc:
        pytest.skip(str(exc))


@pytest.fixture(scope="module")
def real_sitl_netns(arducopter_binary):
    """This module's tests (and every process they start) in a private loopback-only
    network namespace: ArduCopter SITL binds 0.0.0.0."""
    try:
        ctx = private_network_namespace()
        ctx.__enter__()
    except SitlUnavailable as exc:
        pytest.skip(str(exc))
    try:
        yield
    finally:
        ctx.__exit__(None, None, None)


@pytest.fixture
def real_sitl(arducopter_binary, real_sitl_netns, tmp_path):
    """Factory: ``real_sitl(params, speedup=...)`` starts a fresh ArduCopter SITL (``-w``,
    copter.parm plus ``params``) in ``tmp_path/sitl``; every one is killed at teardown."""
    started: list[ArduCopterSitl] = []

    def start(
        params: dict | None = None, *, speedup: float = REAL_SITL_SPEEDUP, name: str = "sitl", scripts: tuple = ()
    ) -> ArduCopterSitl:
        sitl = ArduCopterSitl(
            arducopter_binary, tmp_path / name, params, speedup=speedup, instance=len(started), scripts=scripts
        )
        started.append(sitl)
        try:
            return sitl.start()
        except SitlUnavailable as exc:
            pytest.fail(str(exc))

    yield start
    for sitl in started:
        sitl.stop()
