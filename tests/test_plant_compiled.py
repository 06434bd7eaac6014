"""The plant's and the controller's kernels compiled with numba give the plain-Python
results (stwind_companion/control/jit.py).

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
from stwind_companion.control import controllers
from stwind_companion.control.smc import switch

pytest.importorskip("numba", reason="the compiled plant needs numba (the campaign extra)")

FLY = """
import sys
import numpy as np
from sitl.config import load_sitl_config
from sitl.plant import jit
from stwind_companion.config import load_config
from stwind_companion.control import jit as control_jit
from stwind_companion.simulation import get_scenario, run_scenario

assert jit.COMPILED == control_jit.COMPILED == (sys.argv[2] == "compiled"), jit.COMPILED
plant = load_sitl_config(overrides={"sim": {"inner_loop": sys.argv[3]}})
if sys.argv[4] == "paper-circle":
    kwargs = dict(wind_n=5.0, noise=False, duration_s=8.0)
else:
    kwargs = dict(noise=True, seed=4, duration_s=12.0)
run = run_scenario(load_config(None), get_scenario(sys.argv[4]), sys.argv[5], plant_config=plant, **kwargs)
np.save(sys.argv[1], np.hstack([run.position_ned, run.force_true_n, run.command, run.force_estimate_n]))
"""


def _positions(tmp_path, mode: str, inner: str, scenario: str, controller: str) -> np.ndarray:
    """The run's true positions and wind forces, commands and force estimates, one row per
    controller cycle."""
    env = dict(os.environ)
    env.pop("NUMBA_DISABLE_JIT", None)
    env["STWIND_COMPILE"] = "1"  # the controller core's kernels too (a campaign worker's setting)
    if mode == "python":
        env["NUMBA_DISABLE_JIT"] = "1"
    out = tmp_path / f"{mode}-{inner}-{scenario}-{controller}.npy"
    args = [sys.executable, "-c", FLY, str(out), mode, inner, scenario, controller]
    subprocess.run(args, check=True, env=env, timeout=600)
    return np.load(out)


@pytest.mark.parametrize(
    "inner, scenario, controller",
    [
        ("ardupilot", "paper-circle", "sta-observer"),
        ("paper-sta", "paper-circle", "sta-observer"),
        ("ardupilot", "paper-line", "sta-observer"),
        ("ardupilot", "paper-circle", "pid"),
        ("ardupilot", "paper-circle", "adaptive-sta"),
    ],
)
def test_compiled_and_plain_python_fly_the_same_run(tmp_path, inner, scenario, controller):
    compiled = _positions(tmp_path, "compiled", inner, scenario, controller)
    plain = _positions(tmp_path, "python", inner, scenario, controller)
    assert compiled.shape == plain.shape and compiled.shape[0] > 300
    assert np.max(np.abs(compiled - plain)) <= 1e-9


def test_kernel_copies_of_the_helpers_numba_cannot_call_agree_with_them():
    """The kernels' euler_from_quaternion and _switch restate frames' and smc.switch (the
    controller core's kernels may be plain where the plant's are compiled)."""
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
    # the controller core's only where asked (STWIND_COMPILE=1), as in a campaign's workers
    assert hasattr(controllers.built_in_cycle, "py_func") == (os.environ.get("STWIND_COMPILE") == "1")


def test_the_companion_does_not_import_numba():
    """The companion's process (every command's module loaded, a controller flying a
    cycle) never imports numba unless STWIND_COMPILE=1: the service's
    MemoryDenyWriteExecute=yes makes its import fail, and a first call's compilation would
    stall the control loop for seconds."""
    script = (
        "import sys\n"
        "from stwind_companion.cli import build_parser\n"
        "from stwind_companion.config import load_config\n"
        "from stwind_companion.control import Reference, VehicleState, make_controller\n"
        "build_parser()\n"
        "ctl = make_controller('sta-observer', load_config(None))\n"
        "ctl.update(VehicleState(0.0, (0.0, 0.0, -2.0), (0.0, 0.0, 0.0), 0.0, 0.0, 0.0), Reference((0.0, 0.0, -2.0)), 0.01)\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] in ('numba', 'llvmlite', 'sitl')))\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "STWIND_COMPILE"}
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]", out.stdout


def test_the_kernel_cache_follows_every_kernel_source(tmp_path):
    """numba keys a cached kernel by its own file only; the cache directory is keyed by all
    of the kernels' sources, so a changed callee (a law under the controller's cycle, a
    helper under the plant's step) is never served compiled in its old form."""
    from stwind_companion.control import jit as control_jit

    for name, text in (("laws.py", "a = 1\n"), ("controllers.py", "b = 2\n")):
        (tmp_path / name).write_text(text)
    files = sorted(tmp_path.glob("*.py"))
    before = control_jit.sources_digest(files, tmp_path)
    assert control_jit.sources_digest(files, tmp_path) == before
    (tmp_path / "laws.py").write_text("a = 3\n")  # the callee changes, its caller does not
    assert control_jit.sources_digest(files, tmp_path) != before
    if "NUMBA_CACHE_DIR" not in os.environ and os.environ.get("NUMBA_DISABLE_JIT") != "1":
        import numba

        assert numba.config.CACHE_DIR == str(control_jit.cache_directory())
