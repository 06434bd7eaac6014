"""The app's end-to-end harness: one companion flight (:class:`~stwind_companion.app.runner.Flight`)
against :class:`sitl.server.FakeAutopilot` in the same process, lock-step by default or at a
speed-up, and the configs it flies with (the paper's vehicle on the fake autopilot)."""

from __future__ import annotations

from typing import NamedTuple

from sitl_client import FAST_BOOT_EARLY_GPS

from sitl.autopilot.params import PAPER_VEHICLE_AUTOPILOT
from sitl.config import load_sitl_config
from sitl.server import FakeAutopilot
from stwind_companion.app.demo import MissionWind, start_on_tracking
from stwind_companion.app.runner import Flight
from stwind_companion.config import load_config
from stwind_companion.mavlink.link import mavutil


def _merge(a: dict, b: dict) -> dict:
    out = dict(a)
    for k, v in b.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


class Setup(NamedTuple):
    """The companion's config and the simulator's (the fake autopilot and its plant)."""

    companion: object
    plant: object


def e2e_config(**overrides) -> Setup:
    # At speed-up 5 a stall of a busy test machine counts five times in the loop latency
    # (vehicle time); the latency guard has its own tests with its own limit.
    base = {
        "autopilot": {"boot": FAST_BOOT_EARLY_GPS, "guid_options": 8, **PAPER_VEHICLE_AUTOPILOT},
        "mavlink": {"streams": {"sim_truth_hz": 10.0}},
        "supervisor": {"engage": "on_guided"},
        "link": {"latency_max_s": 0.3},
    }
    merged = _merge(base, overrides)
    plant = {"autopilot": merged.pop("autopilot")}
    return Setup(load_config(overrides=merged), load_sitl_config(overrides=plant))


class Run:
    """One companion flight against the fake autopilot; results for the assertions."""

    def __init__(
        self,
        tmp_path,
        setup: Setup,
        *,
        mission="circle",
        profile=None,
        airborne=True,
        noise=False,
        seed=None,
        speedup=None,
        links=1,
        on_tracking=None,
        on_cycle=None,
        connect_only=False,
    ):
        self.config = config = setup.companion
        self.wind = MissionWind(profile) if profile is not None else None
        kw = {"wind": self.wind} if self.wind is not None else {}
        self.autopilot = FakeAutopilot(
            setup.plant,
            links=["udpin:127.0.0.1:0"] * links,
            lockstep=speedup is None,
            speedup=speedup,
            airborne=airborne,
            noise=noise,
            seed=seed,
            **kw,
        )
        self.autopilot.start()
        self.flight = Flight(
            config,
            url=f"udpout:127.0.0.1:{self.autopilot.ports[0]}",
            mission=mission,
            log_dir=tmp_path,
            time_scale=speedup or 1.0,
        )
        try:
            self.flight.connect()
            if connect_only:
                return
            sup = self.flight.supervisor
            if self.wind is not None:
                start_on_tracking(self.flight, self.wind)
            self.states = []
            sup.state_callbacks.append(lambda old, new, why: self.states.append((new.value, why)))
            if on_tracking is not None:
                sup.state_callbacks.append(lambda old, new, why: on_tracking(self) if new.value == "TRACKING" else None)
            if on_cycle is not None:
                sup.cycle_callbacks.append(lambda: on_cycle(self))
            self.outcome = self.flight.run()
        finally:
            self.summary = self.flight.close()
            self.autopilot.stop()
        assert self.autopilot.error is None

    @property
    def metrics(self) -> dict:
        return self.summary["metrics"]

    def tlog(self) -> list:
        """(direction, message) in the order the companion logged them: 'in' or 'out'."""
        conn = mavutil.mavlink_connection(str(self.flight.flight_log.tlog_path))
        out = []
        while (m := conn.recv_match()) is not None:
            out.append(("out" if m.get_srcComponent() == self.config.mavlink.source_component else "in", m))
        return out
