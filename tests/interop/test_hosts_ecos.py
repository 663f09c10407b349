"""Host: Ecos (``ecospy``, the Ecos co-simulation engine of NTNU) running the exported SSP.

Ecos is a Jacobi master that propagates the FMUs' initial outputs before the first step,
exactly as the project's master does: measured here, the closed loop (1 s, h = 1 ms,
bump, tau = 40 ms, x1(0) = 0.05 m, Gamma = 60 -- the last two from the SSP's parameter
set) equals the project master's result bit for bit. Needs Debian's ``libtbb12``.

Each test runs with both flavours of the FMUs (``flavour``). Measured: the SSP with the
native plant and controller (then beside the Python road player and delay) equals the master
with the same FMUs bit for bit as well, and the Python flavour's master bit for bit here
(asserted: NATIVE_VS_PYTHON of each signal's peak, the back-to-back tolerance).
"""

from __future__ import annotations

import numpy as np
import pytest
from support.hosts import NATIVE_VS_PYTHON, STEP, STOP, rel_error

from cosim.interop.ssp_hosts import ecos_usable

pytestmark = pytest.mark.integration

COMPARED = ("plant.body_displacement", "plant.body_velocity", "plant.body_acceleration",
            "plant.suspension_stroke", "plant.tire_force", "controller.actuator_force",
            "delay.u_delayed", "road.road_height")


@pytest.fixture(scope="module")
def ecos_result(exported_ssp):
    why = ecos_usable()
    if why:
        pytest.skip(why)
    from cosim.interop.ssp_hosts import run_ecos_ssp

    return run_ecos_ssp(exported_ssp, STOP, STEP)


def test_ecos_runs_the_closed_loop_and_equals_the_master(flavour, ecos_result, master_result,
                                                          python_master_result):
    np.testing.assert_allclose(ecos_result["time"], master_result.time, rtol=0, atol=1e-12)
    master_names = {"delay.u_delayed": "actuator_force_delayed"}
    for name in COMPARED:
        column = master_names.get(name, name.split(".", 1)[1])
        host, ours = ecos_result[name], master_result.signals[column]
        python = python_master_result.signals[column]
        if name == "plant.tire_force":
            # At t0 the master's plant holds the first step's road velocity v0 already; in the
            # SSP the connectors start at their start values (road velocity 0), so the first
            # tire force lacks the tire damping b_t v0. From t1 on they are identical.
            v0 = master_result.signals["road_velocity"][0]
            assert host[0] - ours[0] == pytest.approx(1000.0 * v0)
            host, ours, python = host[1:], ours[1:], python[1:]
        assert rel_error(host, ours) <= 1e-14, name
        if flavour == "native":
            assert rel_error(host, python) < NATIVE_VS_PYTHON, name
    # the SSP's parameter set was applied: x1(0) = 0.05, not the FMU default 0.06
    assert ecos_result["plant.body_displacement"][0] == 0.05
    assert np.abs(ecos_result["controller.actuator_force"]).max() > 100.0


def test_ecos_bundled_programs_can_be_made_executable():
    why = ecos_usable()
    if why:
        pytest.skip(why)
    import os

    from cosim.interop.ssp_hosts import make_ecos_binaries_executable

    make_ecos_binaries_executable()
    import ecospy

    exe = os.path.join(os.path.dirname(ecospy.__file__), "binaries", "ecos")
    assert os.access(exe, os.X_OK)


def test_ecos_in_a_fresh_process_outside_the_repository(flavour, exported_ssp, master_result,
                                                        tmp_path):
    """The FMUs' bundled modules, not the repository's, run in a fresh interpreter; with the
    native FMUs, no slave is Python."""
    why = ecos_usable()
    if why:
        pytest.skip(why)
    import re
    import subprocess
    import sys

    script = ("import sys, numpy as np\n"
              "from cosim.interop.ssp_hosts import run_ecos_ssp\n"
              f"r = run_ecos_ssp({str(exported_ssp)!r}, {STOP!r}, {STEP!r})\n"
              "np.save('x1.npy', r['plant.body_displacement'])\n"
              "print(sorted(m for m in sys.modules if m.startswith('ftsc_') and m.endswith("
              "'_slave')))\n")
    proc = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    # Each FMU's slave under the name unique to its build (cosim.build.isolation).
    python_slaves: list[str] = []
    native_slaves = ["quarter_car_plant_slave", "suspension_controller_slave",
                     "input_delay_slave", "road_player_slave"]
    if flavour == "python":
        python_slaves, native_slaves = python_slaves + native_slaves, []
    for stem in python_slaves:
        assert re.search(rf"'ftsc_[0-9a-f]{{12}}_{stem}'", proc.stdout), proc.stdout
    for stem in native_slaves:
        assert stem not in proc.stdout, proc.stdout
    x1 = np.load(tmp_path / "x1.npy")
    np.testing.assert_array_equal(x1, master_result.signals["body_displacement"])
