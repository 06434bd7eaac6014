"""Markers and fixtures shared by the suite.

Markers (``pytest -m NAME``):
- ``real_sitl``: flies the real ArduCopter SITL binary (found by ``$STWIND_ARDUCOPTER``,
  else ``../shared/arducopter-sitl/arducopter`` beside the repository); skipped, with the
  reason, where the binary or a private network namespace is not available.
- ``slow``: longer than a few seconds of wall time.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))

from sitl.ardupilot import ArduCopterSitl, SitlUnavailable, find_arducopter, private_network_namespace  # noqa: E402

SHARED_BINARY = REPO.parent / "shared" / "arducopter-sitl" / "arducopter"
REAL_SITL_SPEEDUP = float(os.environ.get("STWIND_SITL_SPEEDUP", "5"))
"""Vehicle seconds per wall second for the real firmware (5-10 keeps up on 2 cores)."""


def pytest_configure(config):
    config.addinivalue_line("markers", "real_sitl: flies the real ArduCopter SITL binary (skips where absent)")
    config.addinivalue_line("markers", "slow: takes more than a few seconds of wall time")
    config.addinivalue_line(
        "markers", "mavproxy: drives MAVProxy, the ground station (skips where it is not installed)"
    )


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
