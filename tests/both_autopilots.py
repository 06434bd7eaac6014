"""The fake or the real ArduCopter for a test that flies the same way on both.

:func:`autopilot` yields an object with ``port(serial)`` / ``url(serial)`` (SERIAL0 for
the companion, through a relay if the test wants one, SERIAL1 for the test's ground
station): ArduCopterSitl itself, or :class:`FakeLinks` over ``stwind-sitl`` with the 3 kg
preset and its state-estimate model. Both fly the 3 kg "+" frame with GUID_OPTIONS 8 in
``wind_m_s`` from the west.
"""

from __future__ import annotations

import contextlib
from pathlib import Path

import pytest
import yaml
from real_sitl_harness import SITL_PARAMS, ground_station

from stwind_companion import compare

WATCHDOG_LUA = Path(compare.__file__).resolve().parent / "service" / "stwind_watchdog.lua"
AUTOPILOTS = [pytest.param("fake", marks=pytest.mark.slow), pytest.param("real", marks=pytest.mark.real_sitl)]
"""Both twins fly free-running flights of a minute or more: the slow tier."""


class FakeLinks:
    """The fake's two links in the shape of ArduCopterSitl's ``port`` / ``url``."""

    def __init__(self, urls: tuple[str, str]):
        self._urls = urls

    def url(self, serial: int) -> str:
        return self._urls[0 if serial == 0 else 1]

    def port(self, serial: int) -> int:
        return int(self.url(serial).rsplit(":", 1)[1])


@contextlib.contextmanager
def autopilot(kind: str, request, workdir: Path, wind_m_s: float, speedup: float, *, watchdog: bool = False):
    """``kind`` "fake" or "real" at ``speedup``; ``watchdog`` installs the companion's Lua
    watchdog (on the real one: ``scripts/`` and SCR_ENABLE 1)."""
    if kind == "fake":
        preset = compare.PRESET
        if watchdog:
            layered = yaml.safe_load(compare.PRESET.read_text()) or {}
            layered.setdefault("autopilot", {})["companion_watchdog"] = True
            preset = workdir / "fake-preset.yaml"
            preset.write_text(yaml.safe_dump(layered))
        with compare.fake_autopilot(workdir, wind_m_s, preset, speedup, seed=1) as urls:
            fake = FakeLinks(urls)
            gcs = ground_station(fake, serial=1)
            assert gcs.set_param("GUID_OPTIONS", 8) == 8  # as SITL_PARAMS sets it on the real one
            gcs.conn.close()
            yield fake
    else:
        params = {**SITL_PARAMS, "SIM_WIND_SPD": wind_m_s, **({"SCR_ENABLE": 1} if watchdog else {})}
        yield request.getfixturevalue("real_sitl")(params, speedup=speedup, scripts=(WATCHDOG_LUA,) if watchdog else ())
