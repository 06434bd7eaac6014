"""The plant's kernels compiled with numba give the plain-Python plant's results (sitl/plant/jit.py).

The plain-Python path is what a plain install (and the drone) runs; the compiled one is
what the campaign runs with the ``campaign`` extra. Noise off, one scenario: the position
histories agree to 1e-9 m. Both the force-profile path (paper-circle, noise off) and the
air-velocity wind stepped inside the kernel (paper-line: mean wind + Dryden turbulence
through drag, noise on, 12 s so that Dryden draws a second block of normals).
"""

from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pytest

from sitl.plant import attitude_laws, inner_loop, jit, wind
from stwind_companion import frames
from stwind_companion.control.smc import switch

pytest.importorskip("numba", reason="the compiled plant needs numba (the campaign extra)")

FLY = """
import sys
import numpy as np
from sitl.config import load_sitl_config
from sitl.plant import jit
from stwind_companion.config import load_config
from stwind_companion.simulation import get_scenario, run_scenario

assert jit.COMPILED == (sys.argv[2] == "compiled"), jit.COMPILED
plant = load_sitl_config(overrides={"sim": {"inner_loop": sys.argv[3]}})
if sys.argv[4] == "paper-circle":
    kwargs = dict(wind_n=5.0, noise=False, duration_s=8.0)
else:
    kwargs = dict(noise=True, seed=4, duration_s=12.0)
run = run_scenario(load_config(None), get_scenario(sys.argv[4]), "sta-observer", plant_config=plant, **kwargs)
np.save(sys.argv[1], np.hstack([run.position_ned, run.force_true_n]))
"""


def _positions(tmp_path, mode: str, inner: str, scenario: str) -> np.ndarray:
    """The run's true positions and wind forces, one row per controller cycle."""
    env = dict(os.environ)
    env.pop("NUMBA_DISABLE_JIT", None)
    if mode == "python":
        env["NUMBA_DISABLE_JIT"] = "1"
    out = tmp_path / f"{mode}-{inner}-{scenario}.npy"
    subprocess.run([sys.executable, "-c", FLY, str(out), mode, inner, scenario], check=True, env=env, timeout=600)
    return np.load(out)


@pytest.mark.parametrize(
    "inner, scenario", [("ardupilot", "paper-circle"), ("paper-sta", "paper-circle"), ("ardupilot", "paper-line")]
)
def test_compiled_and_plain_python_plants_fly_the_same_run(tmp_path, inner, scenario):
    compiled = _positions(tmp_path, "compiled", inner, scenario)
    plain = _positions(tmp_path, "python", inner, scenario)
    assert compiled.shape == plain.shape and compiled.shape[0] > 300
    assert np.max(np.abs(compiled - plain)) <= 1e-9


def test_kernel_copies_of_the_helpers_numba_cannot_call_agree_with_them():
    """The kernels' euler_from_quaternion and _switch restate frames' and smc.switch."""
    rng = np.random.default_rng(3)
    for _ in range(200):
        q = rng.normal(size=4)
        q = tuple(float(c) for c in q / np.linalg.norm(q))
        assert attitude_laws.euler_from_quaternion(q) == frames.euler_from_quaternion(q)
    for x in (-2.0, -0.3, -0.0, 0.0, 1e-12, 0.4, 3.0):
        for eps in (0.0, 0.5):
            assert attitude_laws.switch(x, eps) == switch(x, eps)
    assert math.isclose(attitude_laws.wrap_pi(3.5 * math.pi), frames.wrap_pi(3.5 * math.pi))


def test_this_process_runs_the_compiled_kernels():
    if os.environ.get("NUMBA_DISABLE_JIT") == "1":
        pytest.skip("NUMBA_DISABLE_JIT=1: the plain-Python plant")
    assert jit.COMPILED
    assert hasattr(inner_loop.inner_loop_update, "py_func")  # a numba dispatcher
    assert hasattr(wind.air_wind_step, "py_func") and hasattr(wind.dryden_step, "py_func")
