"""``cosim export-ssp``: the closed loop as an SSP, run by fmpy.ssp (Jacobi).

Measured (1 s, h = 1 ms, bump, tau = 40 ms, x1(0) = 0.05 m, Gamma = 60):

* fmpy.ssp never reads the FMUs' initial outputs -- every connector starts at 0.0, so
  during the first step the controller senses x1 = 0 instead of x1(0) and the plant gets
  road slope 0. Against the project's master that costs a relative 5e-3 in x1 (2.5e-4 m),
  5e-2 in the body acceleration and the force; against the same scheme on the cores
  (:func:`_hosts.zero_start_jacobi`) fmpy.ssp agrees bit for bit (asserted: 1e-12).
* With a start at rest (x1(0) = 0, the bump starting at 0.1 s) every initial output is
  0 and fmpy.ssp equals the project's master bit for bit (asserted: 1e-12).
* The plant's actuator input is the controller's command exactly tau/h = 40 rows earlier:
  the delay FMU (delay tau - h) keeps the loop delay at tau under a Jacobi master.

Each test with FMUs runs with both flavours of the plant, the controller, the delay and the
road player (``flavour``): :func:`cosim.interop.ssp.export_ssp` packs the FMU paths it is
given, so the native SSP holds only native FMUs.
Measured, it gets the same figures: fmpy.ssp equals the cores' same scheme bit for bit (the
native controller's round-off, about 1e-15 of the peak elsewhere, does not show in this
loop) and the master's native loop from rest bit for bit.
"""

from __future__ import annotations

import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy.ssp.ssd import read_ssd
from support.hosts import (
    CONTROLLER_SET,
    DELAY,
    PLANT_SET,
    STEP,
    STOP,
    experiment,
    late_bump,
    master,
    rel_error,
    zero_start_jacobi,
)

from cosim.engine.experiment import Experiment
from cosim.interop import ssp as ssp_module
from cosim.interop.host_support import needs_execution_tool
from cosim.interop.ssp import COMPONENTS, CONNECTIONS, PARAMETER_SET, export_ssp, loop_spec
from cosim.interop.ssp_hosts import run_fmpy_ssp
from cosim.roads import BumpRoad

pytestmark = pytest.mark.integration

COMPARED = ("plant.body_displacement", "plant.body_acceleration", "plant.suspension_stroke",
            "controller.actuator_force")


def _master_column(result, name):
    return result.signals[name.split(".", 1)[1]]


def test_the_archive_is_a_schema_valid_ssp_with_the_loop(flavour, exported_ssp):
    ssd = read_ssd(str(exported_ssp), validate=True)  # fmpy validates against the SSP 1.0 XSD
    assert {c.name: c.source for c in ssd.system.elements} == {
        comp: f"resources/{model}.fmu" for comp, model in COMPONENTS.items()}
    got = {(c.startElement, c.startConnector, c.endElement, c.endConnector)
           for c in ssd.system.connections}
    assert got == set(CONNECTIONS)
    names = zipfile.ZipFile(exported_ssp).namelist()
    assert "SystemStructure.ssd" in names and len([n for n in names if n.endswith(".fmu")]) == 4
    with tempfile.TemporaryDirectory() as tmp:  # which flavour each packed FMU is
        zipfile.ZipFile(exported_ssp).extractall(tmp)
        python = {model for model in COMPONENTS.values()
                  if needs_execution_tool(Path(tmp, "resources", f"{model}.fmu"))}
    native = ({"QuarterCarPlant", "SuspensionController", "InputDelay", "RoadPlayer"}
              if flavour == "native" else set())
    assert python == set(COMPONENTS.values()) - native
    params = ssp_module.read_parameter_sets(exported_ssp)
    assert params["plant"]["x1_0"] == PLANT_SET["x1_0"]
    assert params["controller"]["Gamma"] == CONTROLLER_SET["Gamma"]
    assert params["controller"]["tau_nominal"] == DELAY
    assert params["delay"] == {"delay": DELAY, "coupling_steps": 1, "initial_output": 0.0}
    assert params["road"]["road"] == 1 and params["road"]["table"] == "road_table.csv"
    assert params["road"]["amplitude"] == 0.1 and params["road"]["step_size"] == STEP
    assert len(ssd.system.elements[0].parameterBindings) == 1
    assert ssd.system.elements[0].parameterBindings[0].parameterValues[0].name == PARAMETER_SET


def test_fmpy_ssp_matches_the_same_scheme_and_differs_from_the_master_only_by_its_start(
        exported_ssp, master_result):
    result = run_fmpy_ssp(exported_ssp, STOP, STEP)
    np.testing.assert_allclose(result["time"], master_result.time[1:], atol=1e-12)
    same_scheme = zero_start_jacobi(experiment(), PLANT_SET, {"law": "ft", **CONTROLLER_SET})
    for name in COMPARED:
        assert rel_error(result[name], same_scheme[name.split(".", 1)[1]]) < 1e-12, name
    deviation = rel_error(result["plant.body_displacement"],
                          _master_column(master_result, "plant.body_displacement")[1:])
    assert 1e-3 < deviation < 1e-2  # measured 5.0e-3: the zero first step, nothing else


def test_fmpy_ssp_equals_the_master_from_rest(flavour_fmus, tmp_path):
    exp = experiment(late_bump(0.1))
    path = export_ssp(tmp_path / "rest.ssp", loop_spec(exp, {"law": "ft"}, {"x1_0": 0.0}),
                      flavour_fmus)
    assert "resources/road_table.csv" in zipfile.ZipFile(
        zipfile.ZipFile(path).open("resources/RoadPlayer.fmu")).namelist()
    reference = master(flavour_fmus, exp, {"x1_0": 0.0})
    result = run_fmpy_ssp(path, STOP, STEP)
    for name in COMPARED:
        assert rel_error(result[name], _master_column(reference, name)[1:]) < 1e-12, name
    assert np.abs(result["plant.body_displacement"]).max() > 1e-3  # the bump moved the body


def test_loop_delay_is_tau_under_a_jacobi_master(exported_ssp):
    result = run_fmpy_ssp(exported_ssp, STOP, STEP)
    d = round(DELAY / STEP)
    applied, command = result["plant.actuator_force"], result["controller.actuator_force"]
    np.testing.assert_array_equal(applied[d:], command[:-d])
    np.testing.assert_array_equal(applied[:d - 1], 0.0)  # zero force before t = 0
    assert np.abs(command).max() > 100.0


@pytest.mark.parametrize("delay,coupling", [(0.04, 0), (0.002, 0), (0.0015, 1), (0.0005, 1)])
def test_the_controller_couples_to_what_the_delay_fmu_delivers(delay, coupling):
    """The delay FMU's line is tau - h: it knows the slope of the force over the coming step
    for tau >= 2h, and the plant then measures the end of the line (coupling 0); below, the
    force is held (1). A coupling the user gives wins."""
    exp = Experiment(road=BumpRoad(), stop_time=STOP, step=STEP, delay=delay)
    assert ssp_module.delay_ramps(delay, STEP) is (coupling == 0)
    assert loop_spec(exp).controller_parameters["coupling_delay_steps"] == coupling
    given = loop_spec(exp, {"coupling_delay_steps": 3}).controller_parameters
    assert given["coupling_delay_steps"] == 3
