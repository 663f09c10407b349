"""``cosim export-ssp --vehicle full --fmus native``: the full vehicle's loop (four road
players, four controllers, four input delays, the vehicle plant) as an SSP, in libcosim,
fmpy.ssp, the C host (each FMU alone) and as one fmucontainer FMU, against the project's
master, :func:`cosim.engine.vehicle_run.run_vehicle` (issue 23, item 8).

The experiment: 1 s of iso8608-C (coherent tracks: left and right differ), tau = 40 ms at
each corner, Gamma = 60, heave(0) = 0.05 m and roll(0) = 0.01 rad (so that a host which
ignored the SSP's parameter sets would not agree). What is expected, and why
(docs/ssp-hosts.md, "The full vehicle"):

* the rear roads are the front ones wheelbase / speed = 224 steps later, row for row;
* libcosim: within 1e-13 of each peak, the roads bitwise (its nanosecond time grid, as for
  the quarter car); Ecos: bitwise but for the tire forces at t_0 (b_t v0, as there);
* the container (fmpy and the C host) and each FMU alone in the C host: bit for bit (the
  arithmetic is the master's);
* fmpy.ssp: bitwise but for round-off (1e-12) from rest on a road level at the start; on
  any other start its zero first step sets it apart (as for the quarter car).
"""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from support.hosts import rel_error
from support.ssp_alone import (
    compile_c_host,
    run_alone,
    run_container_in_c_host,
    ssd_ports,
)
from support.ssp_alone import vehicle_column as column

from cosim import defaults
from cosim.cli.main import main
from cosim.engine.vehicle_run import run_vehicle, vehicle_experiment
from cosim.interop.container import run_container_fmpy, toolbox_missing
from cosim.interop.host_support import needs_execution_tool
from cosim.interop.ssp import read_parameter_sets
from cosim.interop.ssp_hosts import connectors, ecos_usable
from cosim.interop.vehicle_ssp import DEFAULT_STRINGS, vehicle_loop_spec
from cosim.roads.vehicle import CORNERS
from fmu_vehicle.parameters import VehicleParameters

pytestmark = pytest.mark.integration

STOP, STEP, TAU = 1.0, 1e-3, 0.04
N = round(STOP / STEP)
ROAD = "iso8608-C"
CONTROLLER_SET = {"Gamma": 60.0}
PLANT_SET = {"heave_0": 0.05, "roll_0": 0.01}
#: libcosim against the master, of each signal's peak: the round-off of its time grid
#: (the quarter car's tolerance, tests/interop/test_native_ssp_hosts.py).
LIBCOSIM_TOLERANCE = 1e-13


def _args() -> list[str]:
    sets = [a for k, v in CONTROLLER_SET.items() for a in ("--set", f"{k}={v!r}")]
    sets += [a for k, v in PLANT_SET.items() for a in ("--plant-set", f"{k}={v!r}")]
    return ["--road", ROAD, "--delay", repr(TAU), "--stop-time", repr(STOP), "--step",
            repr(STEP), *sets]


@pytest.fixture(scope="module")
def fmu_dir(native_fmus, native_vehicle_fmu, tmp_path_factory):
    """A ``--fmu-dir`` whose ``native/`` holds the session's native FMUs and the vehicle."""
    folder = tmp_path_factory.mktemp("vehicle_fmu_dir")
    (folder / "native").mkdir()
    for name, path in {**native_fmus, "VehicleRidePlant": native_vehicle_fmu}.items():
        (folder / "native" / f"{name}.fmu").symlink_to(path)
    return folder


def _export(fmu_dir, out: Path, *options: str) -> Path:
    assert main(["export-ssp", "--vehicle", "full", "--fmus", "native", "--fmu-dir",
                 str(fmu_dir), "--out", str(out), *options]) == 0
    return out


@pytest.fixture(scope="module")
def ssp(fmu_dir, tmp_path_factory):
    return _export(fmu_dir, tmp_path_factory.mktemp("vehicle_ssp") / "vehicle.ssp", *_args())


def _master(native_fmus, native_vehicle_fmu, road=ROAD, plant=None) -> dict[str, np.ndarray]:
    fmus = {"VehicleRidePlant": native_vehicle_fmu,
            "SuspensionController": native_fmus["SuspensionController"]}
    result = run_vehicle(fmus, road, controller="ft", delay=TAU, parameters=CONTROLLER_SET,
                         plant_parameters=PLANT_SET if plant is None else plant,
                         stop_time=STOP, step=STEP)
    assert result.success, result.message
    return {"time": result.time, **result.signals}


@pytest.fixture(scope="module")
def master(native_fmus, native_vehicle_fmu):
    return _master(native_fmus, native_vehicle_fmu)


@pytest.fixture(scope="module")
def c_host(tmp_path_factory):
    try:
        return compile_c_host(tmp_path_factory.mktemp("vehicle_c_host") / "c_host")
    except FileNotFoundError as exc:
        pytest.skip(str(exc))


def _rear_steps() -> int:
    n = VehicleParameters().wheelbase / defaults.SPEED / STEP
    assert n == pytest.approx(round(n), abs=1e-9)  # a whole number of steps (224)
    return round(n)


def _table(ssp: Path, corner: str) -> list[str]:
    """The rows of corner ``corner``'s road table, as written: the same in every
    RoadPlayer copy, and its own copy's default table (for the hosts that set no String)."""
    with zipfile.ZipFile(ssp) as zf:
        copies = {c: zipfile.ZipFile(zf.open(f"resources/RoadPlayer_{c}.fmu")) for c in CORNERS}
        named = {copies[c].read(f"resources/road_table_{corner}.csv") for c in CORNERS}
        assert len(named) == 1
        assert copies[corner].read("resources/road_table.csv") in named
    return named.pop().decode().splitlines()[1:]


def test_the_ssp_holds_the_vehicles_loop_wired_by_corner(ssp, tmp_path):
    ports = ssd_ports(ssp)
    assert set(ports) == {"plant", *(f"{kind}_{c}" for kind in ("road", "controller", "delay")
                                     for c in CORNERS)}
    sources = [p["source"] for p in ports.values()]
    assert len(set(sources)) == 13  # each component its own FMU file
    zipfile.ZipFile(ssp).extractall(tmp_path)
    assert not any(needs_execution_tool(tmp_path / s) for s in sources)
    plant_inputs = sorted(i for i, _ in ports["plant"]["inputs"])
    assert plant_inputs == sorted(f"{n}_{c}" for c in CORNERS for n in (
        "road_height", "road_velocity", "actuator_force", "actuator_force_rate"))
    for c in CORNERS:
        assert dict(ports["plant"]["inputs"])[f"road_height_{c}"] == f"road_{c}.road_height"
        assert dict(ports["plant"]["inputs"])[f"actuator_force_{c}"] == f"delay_{c}.u_delayed"
        assert ports[f"delay_{c}"]["inputs"] == [("u", f"controller_{c}.actuator_force")]
        sensed = ports[f"controller_{c}"]["inputs"]
        assert sensed and all(src == f"plant.{name}_{c}" for name, src in sensed)


def test_the_rear_roads_are_the_front_ones_a_wheelbase_later(ssp):
    n = _rear_steps()
    for front, rear in (("fl", "rl"), ("fr", "rr")):
        f, r = _table(ssp, front), _table(ssp, rear)
        heights_f = [row.split(",")[1] for row in f]
        heights_r = [row.split(",")[1] for row in r]
        assert heights_r[n:] == heights_f[:-n]  # the same digits: the same floats
        assert set(heights_r[:n]) == {heights_f[0]}  # before the road: its first height
    assert _table(ssp, "fl") != _table(ssp, "fr")  # two tracks


def test_libcosim_runs_it_as_the_master_to_round_off(ssp, master):
    pytest.importorskip("libcosimpy", reason="libcosimpy is not installed")
    from cosim.interop.ssp_hosts import run_libcosim_ssp

    result = run_libcosim_ssp(ssp, STOP, STEP)
    np.testing.assert_allclose(result["time"], master["time"][1:], rtol=0, atol=1e-12)
    errors = {}
    for name in connectors(ssp):
        ours, theirs = master[column(name)][1:], result[name]
        if name.endswith(".road_velocity"):  # the master's last row holds 0 (no step follows)
            ours, theirs = ours[:-1], theirs[:-1]
        errors[name] = rel_error(theirs, ours) if np.any(ours) else float(np.max(np.abs(theirs)))
    assert max(errors.values()) < LIBCOSIM_TOLERANCE, errors
    assert all(errors[f"road_{c}.road_height"] == 0.0 for c in CORNERS)
    n = _rear_steps()
    np.testing.assert_array_equal(result["road_rl.road_height"][n:],
                                  result["road_fl.road_height"][:-n])
    assert np.abs(result["plant.roll"]).max() > 1e-3  # the tracks differ: it rolls


def test_ecos_runs_it_as_the_master_but_for_the_first_tire_forces(ssp, master):
    """Ecos initialises the plant with its road-velocity inputs at 0 (the master: the first
    step's slopes v0), so each tire force at t_0 lacks b_t v0; all else is bitwise."""
    why = ecos_usable()
    if why:
        pytest.skip(why)
    from cosim.interop.ssp_hosts import run_ecos_ssp

    result = run_ecos_ssp(ssp, STOP, STEP)
    b_t = read_parameter_sets(ssp)["plant"]["b_t"]
    for name in connectors(ssp):
        ours, theirs = master[column(name)], result[name]
        if name.endswith(".road_velocity"):
            ours, theirs = ours[:-1], theirs[:-1]
        if name.startswith(("plant.tire_force_", "plant.tire_load_ratio_")):
            ours, theirs = ours[1:], theirs[1:]
        np.testing.assert_array_equal(theirs, ours, err_msg=name)
    for c in CORNERS:
        v0 = master[f"road_velocity_{c}"][0]
        gap = result[f"plant.tire_force_{c}"][0] - master[f"tire_force_{c}"][0]
        assert gap == pytest.approx(b_t * v0, rel=1e-9, abs=1e-12), c
    assert any(master[f"road_velocity_{c}"][0] != 0.0 for c in CORNERS)


def test_each_fmu_alone_in_the_c_host_equals_the_master(ssp, master, c_host, tmp_path):
    for component in ssd_ports(ssp):
        alone = run_alone(c_host, ssp, component, master, STEP, tmp_path, column=column)
        np.testing.assert_array_equal(alone["time"], np.arange(N + 1) * STEP)
        for name, values in alone.items():
            if name == "time":
                continue
            ours = master[column(name)]
            if name.endswith(".road_velocity"):
                values, ours = values[:-1], ours[:-1]
            np.testing.assert_array_equal(values, ours, err_msg=name)
    assert np.abs(master["actuator_force_rr"]).max() > 100.0


def test_fmpy_ssp_runs_it_as_the_master_from_rest(fmu_dir, native_fmus, native_vehicle_fmu,
                                                  tmp_path):
    """fmpy.ssp never reads the initial outputs (every input is 0 in the first step): from
    rest on a road level at the start (a bump 2 m ahead), where every initial output is 0,
    that costs nothing and it computes the master's loop."""
    from cosim.interop.ssp_hosts import run_fmpy_ssp

    road = tmp_path / "late_bump.csv"
    x = np.linspace(0.0, 20.0, 2001)
    z = np.where((x > 2.0) & (x < 7.0), 0.05 * (1 - np.cos(2 * np.pi * (x - 2.0) / 5.0)), 0.0)
    np.savetxt(road, np.column_stack([x, z]), delimiter=",", comments="",
               header="distance [m],height [m]", fmt="%.17g")
    rest = ["--road", str(road), "--delay", repr(TAU), "--stop-time", repr(STOP), "--step",
            repr(STEP), "--set", "Gamma=60.0", "--plant-set", "heave_0=0.0"]
    ssp = _export(fmu_dir, tmp_path / "rest.ssp", *rest)
    reference = _master(native_fmus, native_vehicle_fmu, str(road), {"heave_0": 0.0})
    result = run_fmpy_ssp(ssp, STOP, STEP, default_strings=DEFAULT_STRINGS)
    np.testing.assert_allclose(result["time"], reference["time"][1:], rtol=0, atol=1e-12)
    for name in connectors(ssp):
        ours, theirs = reference[column(name)][1:], result[name]
        if name.endswith(".road_velocity"):
            ours, theirs = ours[:-1], theirs[:-1]
        if np.any(ours):
            assert rel_error(theirs, ours) < 1e-12, name
        else:  # the roll of a road equal left and right, say
            assert np.max(np.abs(theirs)) < 1e-12, name
    assert np.abs(reference["body_acceleration_rl"]).max() > 1.0


@pytest.fixture(scope="module")
def container(fmu_dir, tmp_path_factory):
    why = toolbox_missing()
    if why:
        pytest.skip(why)
    out = tmp_path_factory.mktemp("vehicle_container")
    _export(fmu_dir, out / "vehicle.ssp", *_args(), "--container", str(out / "vehicle.fmu"))
    return out / "vehicle.fmu"


def test_the_container_in_fmpy_and_in_the_c_host_equals_the_master(container, master,
                                                                   c_host, tmp_path):
    in_fmpy = run_container_fmpy(container, STOP, STEP)
    assert not needs_execution_tool(container)
    names = [n for n in in_fmpy if n != "time"]
    assert len(names) == 41 + 4 * 5  # every plant output, and the corners' connected ones
    np.testing.assert_array_equal(in_fmpy["time"], master["time"])
    for name in names:
        ours = master[column(name)]
        theirs = in_fmpy[name]
        if name.endswith(".road_velocity"):
            ours, theirs = ours[:-1], theirs[:-1]
        np.testing.assert_array_equal(theirs, ours, err_msg=name)
    in_c = run_container_in_c_host(c_host, container, STEP, N, tmp_path)
    for name in ["time", *names]:
        np.testing.assert_array_equal(in_c[name], in_fmpy[name], err_msg=name)


def test_past_its_sampled_road_each_player_holds_its_wheels_last_height(
        fmu_dir, native_fmus, native_vehicle_fmu, c_host, tmp_path, capsys):
    """``--road-past-end hold``: the Belgian block is 10 m long, 0.8 s at 12.5 m/s for the
    front wheels and 0.224 s more for the rear ones; the run lasts 1.2 s. Each FMU of the
    SSP alone in the C host computes the master's ``past_end="hold"`` run bit for bit."""
    stop, road = 1.2, "belgian-block"
    n = round(stop / STEP)
    options = [*_args(), "--road", road, "--stop-time", repr(stop)]
    refused = tmp_path / "refused.ssp"
    assert main(["export-ssp", "--vehicle", "full", "--fmus", "native", "--fmu-dir",
                 str(fmu_dir), "--out", str(refused), *options]) == 2
    assert "--road-past-end hold" in capsys.readouterr().err and not refused.exists()
    ssp = _export(fmu_dir, tmp_path / "held.ssp", *options, "--road-past-end", "hold")
    fmus = {"VehicleRidePlant": native_vehicle_fmu,
            "SuspensionController": native_fmus["SuspensionController"]}
    result = run_vehicle(fmus, road, controller="ft", delay=TAU, parameters=CONTROLLER_SET,
                         plant_parameters=PLANT_SET, stop_time=stop, step=STEP,
                         past_end="hold")
    assert result.success, result.message
    master = {"time": result.time, **result.signals}
    late = master["time"] >= 1.05  # past the end for every wheel
    for c in CORNERS:
        z = master[f"road_height_{c}"]
        assert np.all(z[late] == z[late][0]) and np.any(z[~late] != z[late][0]), c
    for component in ssd_ports(ssp):
        alone = run_alone(c_host, ssp, component, master, STEP, tmp_path, column=column)
        np.testing.assert_array_equal(alone["time"], np.arange(n + 1) * STEP)
        for name, values in alone.items():
            ours = master[column(name)] if name != "time" else values
            if name.endswith(".road_velocity"):
                values, ours = values[:-1], ours[:-1]
            np.testing.assert_array_equal(values, ours, err_msg=name)


def test_the_vehicle_export_refuses_what_it_cannot_carry(tmp_path, capsys):
    out = tmp_path / "v.ssp"
    assert main(["export-ssp", "--vehicle", "full", "--plant-set", "x1_0=0.05", "--out",
                 str(out)]) == 2
    assert "VehicleRidePlant has no parameter(s) x1_0" in capsys.readouterr().err
    assert not out.exists()



def test_plain_fmucontainer_loses_the_road_tables_too(fmu_dir, master, tmp_path):
    """The toolbox's own command drops the SSD's parameter sets (docs/fmucontainer.md): for
    the vehicle also each road player's ``road`` = table, so every corner plays the
    player's default road, the bump of the paper (A = 0.1 m, L = 5 m, V = 12.5 m/s),
    undelayed at the rear."""
    if toolbox_missing():
        pytest.skip(toolbox_missing())
    ssp = _export(fmu_dir, tmp_path / "vehicle.ssp", *_args())
    proc = subprocess.run([sys.executable, "-m", "fmu_manipulation_toolbox.cli.fmucontainer",
                           "-container", f"{ssp.name}:{STEP!r}"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    names = [f"roadplayer_{c}.road_height" for c in CORNERS]
    plain = run_container_fmpy(tmp_path / "vehicle.fmu", STOP, STEP, names)
    t = plain["time"]
    bump = np.where(t <= 5.0 / 12.5, 0.05 * (1.0 - np.cos(2.0 * np.pi * 12.5 * t / 5.0)), 0.0)
    for name in names:
        np.testing.assert_allclose(plain[name], bump, rtol=0, atol=1e-15, err_msg=name)
    assert np.abs(bump - master["road_height_rl"]).max() > 0.05


def test_each_corner_gets_the_coupling_steps_of_its_own_delay():
    """A corner's controller compensates the force line its own delay FMU hands the plant:
    coupling_delay_steps 0 when its line tau - h is at least a step (tau >= 2h), else 1."""
    experiment = vehicle_experiment("bump", stop_time=0.1, step=STEP)
    delays = {"fl": 0.04, "fr": 0.002, "rl": 0.0015, "rr": 0.0}
    spec = vehicle_loop_spec(experiment, delays, {"rr": {"Gamma": 60.0}})
    got = {c: spec.controller_parameters[c]["coupling_delay_steps"] for c in CORNERS}
    assert got == {"fl": 0, "fr": 0, "rl": 1, "rr": 1}
    assert {c: spec.controller_parameters[c]["tau_nominal"] for c in CORNERS} == delays
    assert spec.controller_parameters["rr"]["Gamma"] == 60.0
    assert "Gamma" not in spec.controller_parameters["fl"]
