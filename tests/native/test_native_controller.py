"""The native SuspensionController through FMI: its refusals the FMI way and its FMU state
(the core itself is compared with the Python one in test_controller_core_*.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from support.native_fmi import NativeSlave

pytestmark = pytest.mark.integration

FMI_OK, FMI_DISCARD, FMI_ERROR = 0, 2, 3
H = 1e-3
SENSORS = ("body_displacement", "body_velocity", "body_acceleration")
OUTPUTS = ("actuator_force", "actuator_force_rate", "S", "r", "e_u", "regression_target",
           "W_norm", "O_norm", "lambda_min_H", "W_hat[1]", "W_hat[64]")


@pytest.fixture
def controller(native_fmus):
    slave = NativeSlave(native_fmus["SuspensionController"], "controller")
    yield slave
    slave.free()


def _drive(slave, k0: int, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    vrs = [slave.vr[s] for s in SENSORS]
    rows = []
    for k in range(k0, k0 + n):
        slave.fmu.setReal(vrs, list(rng.normal(size=3) * [0.02, 0.2, 2.0]))
        slave.fmu.doStep(k * H, H)
        rows.append(slave.get(OUTPUTS))
    return np.array(rows)


def test_a_bad_parameter_is_fmi2error_at_exit_init_with_one_message(controller):
    controller.fmu.setupExperiment(startTime=0.0)
    controller.fmu.enterInitializationMode()
    controller.set("Gamma", -5.0)
    controller.set("law", "fastest%s%n")
    assert controller.status("exitInitializationMode") == FMI_ERROR
    assert len(controller.errors()) == 1
    text = controller.errors()[0]
    assert "Gamma" in text and "-5.0" in text
    assert "fastest%s%n" in text  # the text reaches a printf-style logger intact
    assert controller.status("doStep", 0.0, H) == FMI_ERROR


def test_a_text_parameter_too_long_is_refused(controller):
    controller.fmu.setupExperiment(startTime=0.0)
    controller.fmu.enterInitializationMode()
    controller.set("fls_centres", ",".join(["1"] * 600))
    assert controller.status("exitInitializationMode") == FMI_ERROR
    assert "fls_centres" in controller.errors()[-1]


def test_a_non_finite_sensor_is_discarded_with_the_outputs_held(controller):
    assert controller.start({"tau_nominal": 0.04}) == FMI_OK
    _drive(controller, 0, 50, seed=1)
    held = controller.get(OUTPUTS)
    controller.set("body_velocity", math.inf)
    assert controller.status("doStep", 50 * H, H) == FMI_DISCARD
    assert controller.get(OUTPUTS) == held
    assert "body_velocity = inf" in controller.errors()[-1]


def test_another_step_size_than_the_first_is_fmi2error(controller):
    assert controller.start() == FMI_OK
    _drive(controller, 0, 3, seed=2)
    before = controller.get(OUTPUTS)
    assert controller.status("doStep", 3 * H, 2 * H) == FMI_ERROR
    assert "fixed step" in controller.errors()[-1]
    assert controller.get(OUTPUTS) == before
    assert controller.status("doStep", 3 * H, H) == FMI_OK  # and it goes on


def test_state_round_trips_mid_run_are_bitwise(controller, native_fmus):
    assert controller.start({"tau_nominal": 0.04, "law": "emod"}) == FMI_OK
    _drive(controller, 0, 100, seed=3)
    state = controller.fmu.getFMUstate()
    data = controller.fmu.serializeFMUstate(state)
    first = _drive(controller, 100, 200, seed=4)
    controller.fmu.setFMUstate(state)
    np.testing.assert_array_equal(_drive(controller, 100, 200, seed=4), first)
    controller.fmu.freeFMUstate(state)
    other = NativeSlave(native_fmus["SuspensionController"], "other")
    try:  # a new instance, never initialised: the state brings parameters and core
        other.fmu.setFMUstate(other.fmu.deSerializeFMUstate(data))
        np.testing.assert_array_equal(_drive(other, 100, 200, seed=4), first)
    finally:
        other.free()


def test_a_corrupted_state_is_refused_and_changes_nothing(controller):
    assert controller.start() == FMI_OK
    _drive(controller, 0, 20, seed=5)
    data = bytearray(controller.fmu.serializeFMUstate(controller.fmu.getFMUstate()))
    before = controller.get(OUTPUTS)
    data[-100] ^= 0x01
    assert controller.status("deSerializeFMUstate", bytes(data)) == FMI_ERROR
    assert "checksum" in controller.errors()[-1]
    assert controller.status("deSerializeFMUstate", bytes(data[:50])) == FMI_ERROR
    assert controller.get(OUTPUTS) == before


def test_the_masters_error_names_the_refused_parameter(native_fmus):
    """The project's master logs through a ctypes callback that does not format: the text
    reaches it with '%' doubled, which it undoes (as for the Python flavour)."""
    from cosim.engine.fmu_instance import FMUInstance
    from cosim.errors import FMUStepError

    inst = FMUInstance(native_fmus["SuspensionController"], "controller")
    try:
        with pytest.raises(FMUStepError) as info:
            inst.initialize(0.0, 1.0, {"Gamma": -5.0, "law": "x%sy"})
    finally:
        inst.free()
    text = str(info.value)
    assert "exitInitializationMode returned Error" in text
    assert "Gamma = -5.0 is out of range" in text and "'x%sy'" in text


def test_integer_boolean_and_string_parameters_are_set_and_read_by_type(controller):
    controller.fmu.setupExperiment(startTime=0.0)
    controller.fmu.enterInitializationMode()
    vr = controller.vr
    controller.fmu.setInteger([vr["coupling_delay_steps"]], [0])
    controller.fmu.setBoolean([vr["delay_compensation"]], [False])
    controller.fmu.setString([vr["law"], vr["integrator"]], ["sigma", "euler"])
    assert controller.fmu.getInteger([vr["coupling_delay_steps"]]) == [0]
    assert controller.fmu.getBoolean([vr["delay_compensation"]]) == [False]
    assert controller.fmu.getString([vr["law"], vr["integrator"]]) == [b"sigma", b"euler"]
    assert controller.status("getBoolean", [vr["coupling_delay_steps"]]) == FMI_ERROR
    controller.fmu.setInteger([vr["coupling_delay_steps"]], [-1])
    assert controller.status("exitInitializationMode") == FMI_ERROR
    assert "coupling_delay_steps" in controller.errors()[-1]


def test_real_get_and_set_refuse_each_bad_reference_with_its_name(controller):
    """fmi2GetReal and fmi2SetReal check every reference with one table look-up: an
    unknown reference, one of another type, an output set, a parameter set while stepping
    are fmi2Error with the message naming it; nothing is set then."""
    vr = controller.vr
    assert controller.start() == FMI_OK
    _drive(controller, 0, 3, seed=6)
    sensors = [vr[s] for s in SENSORS]
    unknown = max(vr.values()) + 1
    assert controller.status("getReal", [vr["S"], unknown]) == FMI_ERROR
    assert f"value reference {unknown} is not a variable" in controller.errors()[-1]
    assert controller.status("getReal", [vr["coupling_delay_steps"]]) == FMI_ERROR
    assert "is a Integer, not a Real" in controller.errors()[-1]
    assert controller.status("setReal", sensors + [vr["S"]], [0.5, 0.5, 0.5, 1.0]) == FMI_ERROR
    assert "S (value reference" in controller.errors()[-1] and "output" in controller.errors()[-1]
    assert controller.status("setReal", [vr["Gamma"]], [1.0]) == FMI_ERROR
    assert "fixed parameter" in controller.errors()[-1]
    assert controller.fmu.getReal(sensors) != [0.5, 0.5, 0.5]  # the refused set set nothing
    assert controller.status("setReal", sensors, [0.01, 0.1, 1.0]) == FMI_OK
    assert controller.fmu.getReal(sensors + sensors[:1]) == [0.01, 0.1, 1.0, 0.01]
    # consecutive references (fmi2GetReal's run of Reals) that reach past the last Real
    real = {v.valueReference for v in controller.md.modelVariables if v.type == "Real"}
    end = min(r for r in real if r + 1 not in real and r >= 4)
    run = list(range(end - 4, end + 1))
    assert set(run) <= real and len(controller.fmu.getReal(run)) == 5
    assert controller.status("getReal", run + [end + 1]) == FMI_ERROR
    assert f"value reference {end + 1}" in controller.errors()[-1]
