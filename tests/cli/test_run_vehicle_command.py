"""``cosim run --vehicle full`` (cosim/cli/run_vehicle.py): the full vehicle from the
options of ``cosim run``: its result files in every format, ``metrics.json`` (the body's
ISO 2631-1 comfort, each corner's quarter-car metrics, the set-up), ``run.png``; Ctrl-C
keeps what ran; ``--from`` repeats a run; ``--fmi 3`` runs the FMI 3.0 variants; bad
settings are refused, each named, before anything is built or written."""

from __future__ import annotations

import json
import math
import signal

import numpy as np
import pytest

from cosim.build.native import native_supported
from cosim.build.vehicle import build_vehicle_fmu
from cosim.cli import run_vehicle as run_vehicle_cli
from cosim.cli.main import main
from cosim.engine.results import read_csv
from cosim.metrics import iso2631

pytestmark = pytest.mark.integration

#: ISO 2631-1:1997, 8.2.2, comfort of a seated person: the factors of the vertical axis and
#: of the rotations on the seat surface [m/rad], written here apart from the code.
K_Z, R_PITCH, R_ROLL = 1.0, 0.40, 0.63


@pytest.fixture(scope="module")
def vehicle_dir(tmp_path_factory, fmus, vehicle_fmu, request):
    """A ``--fmu-dir`` with the quarter car's FMUs and the vehicle, each native where it
    can be built (in ``native/``: the default flavour, 10-30x faster), Python beside."""
    folder = tmp_path_factory.mktemp("vehicle_fmus")
    for name, path in {**fmus, "VehicleRidePlant": vehicle_fmu}.items():
        (folder / f"{name}.fmu").symlink_to(path)
    if not native_supported():
        (folder / "native").mkdir()
        native = {**request.getfixturevalue("native_fmus"),
                  "VehicleRidePlant": request.getfixturevalue("native_vehicle_fmu")}
        for name, path in native.items():
            (folder / "native" / f"{name}.fmu").symlink_to(path)
    return folder


def test_a_vehicle_run_writes_its_files_metrics_and_figure(tmp_path, vehicle_dir, capsys):
    out = tmp_path / "out"
    status = main(["run", "--vehicle", "full", "--fmu-dir", str(vehicle_dir), "--stop-time",
                   "1", "--delay", "0.02", "--set", "Gamma=80", "--set", "plant.heave_0=0.03",
                   "--format", "csv", "--format", "npz", "--out", str(out)])
    assert status == 0, capsys.readouterr().err
    said = capsys.readouterr().out
    assert "ft at each corner on bump" in said and "tau = 20 ms" in said
    assert "a_v" in said and "rr: stroke peak" in said
    signals = read_csv(out / "result.csv")
    assert len(signals["time"]) == 1001 and signals["heave"][0] == 0.03
    np.testing.assert_array_equal(signals["actuator_force_delayed_rr"][20:],
                                  signals["actuator_force_rr"][:-20])
    with np.load(out / "result.npz") as npz:  # the same rows, bit for bit
        for name, values in signals.items():
            np.testing.assert_array_equal(npz[name], values, err_msg=name)
    assert (out / "run.png").stat().st_size > 20_000

    m = json.loads((out / "metrics.json").read_text())
    assert m["success"] is True and m["message"] == "completed" and m["end_time"] == 1.0
    fs = 1.0 / 0.001
    body = m["body"]
    # From the CSV, by the test's own sums and ISO 2631-1's filters (not the accumulator).
    assert body["heave_peak"] == np.max(np.abs(signals["heave"]))
    assert body["pitch_peak"] == np.max(np.abs(signals["pitch"]))
    assert body["roll_peak"] == 0.0  # a bump on both tracks: no roll
    np.testing.assert_allclose(body["heave_rms"], np.sqrt(np.mean(signals["heave"] ** 2)),
                               rtol=1e-12)
    a_z = iso2631.weighted_rms(signals["heave_acceleration"], fs, weighting="k")
    a_p = iso2631.weighted_rms(signals["pitch_acceleration"], fs, weighting="e")
    np.testing.assert_allclose(body["heave_acceleration_wk_rms"], a_z, rtol=1e-12)
    np.testing.assert_allclose(body["pitch_acceleration_we_rms"], a_p, rtol=1e-12)
    assert a_z > 0.1 and a_p > 0.01
    np.testing.assert_allclose(body["vibration_total_value"],
                               math.hypot(K_Z * a_z, R_PITCH * a_p, R_ROLL * 0.0), rtol=1e-12)
    for corner in ("fl", "fr", "rl", "rr"):
        c = m["corners"][corner]
        stroke = np.max(np.abs(signals[f"suspension_stroke_{corner}"]))
        ratio = np.max(signals[f"tire_load_ratio_{corner}"])
        assert c["suspension_stroke_peak"] == stroke and c["pr3_satisfied"] == (stroke < 0.15)
        assert c["tire_load_ratio_peak"] == ratio and c["pr2_satisfied"] == (ratio < 1.0)
        np.testing.assert_allclose(
            c["actuator_force_rms"], np.sqrt(np.mean(signals[f"actuator_force_{corner}"] ** 2)),
            rtol=1e-12)
        assert {"body_acceleration_wk_rms", "vdv", "settling_time", "stable"} <= set(c)
    assert m["pr3_satisfied"] == all(m["corners"][c]["pr3_satisfied"] for c in m["corners"])

    settings, parameters = m["settings"], m["parameters"]
    assert settings["vehicle"]["value"] == "full"
    assert settings["delay"] == {"value": 0.02, "source": "option"}
    assert settings["controller"] == {"value": "ft", "source": "default"}
    assert settings["format"]["value"] == ["csv", "npz"]
    for corner in ("fl", "fr", "rl", "rr"):
        assert parameters["controller"][corner]["Gamma"] == {"value": 80, "source": "--set"}
        assert parameters["controller"][corner]["tau_nominal"] == {"value": 0.02,
                                                                   "source": "delay"}
    assert parameters["plant"]["heave_0"] == {"value": 0.03, "source": "--set"}
    assert parameters["plant"]["m_body"]["source"] == "default"
    provenance = m["provenance"]
    assert set(provenance["fmus"]) == {"SuspensionController", "VehicleRidePlant"}
    # --fmus left out: the vehicle's flavour chosen as the quarter car's, native where built
    flavour = provenance["fmus"]["VehicleRidePlant"]["flavour"]
    assert flavour == ("python" if native_supported() else "native"), flavour
    np.testing.assert_allclose(provenance["road"]["rear_delay_s"], 2.8 / 12.5, rtol=1e-12)
    assert provenance["command"][0] == "cosim"
    assert provenance["wall_time_s"] > 0


def test_a_vehicle_run_writes_mdf4(tmp_path, vehicle_dir, capsys):
    asammdf = pytest.importorskip("asammdf")
    out = tmp_path / "out"
    status = main(["run", "--vehicle", "full", "--fmu-dir", str(vehicle_dir), "--stop-time",
                   "0.2", "--controller", "skyhook", "--format", "mdf4", "--format", "csv",
                   "--no-plot", "-q", "--out", str(out)])
    assert status == 0, capsys.readouterr().err
    signals = read_csv(out / "result.csv")
    with asammdf.MDF(out / "result.mf4") as mdf:
        for name in ("heave", "roll_acceleration", "tire_load_ratio_rl", "actuator_force_fr"):
            channel = mdf.get(name)
            np.testing.assert_array_equal(channel.samples, signals[name], err_msg=name)
            np.testing.assert_array_equal(channel.timestamps, signals["time"])
        assert mdf.get("pitch").unit == "rad"
    assert not (out / "run.png").exists()
    m = json.loads((out / "metrics.json").read_text())
    assert m["parameters"]["controller"]["rr"]["c_sky"]["source"] in ("default", "controller")


def test_an_interrupted_vehicle_run_keeps_its_rows_and_says_so(tmp_path, vehicle_dir,
                                                               monkeypatch, capsys):
    """Ctrl-C (SIGINT to this process, after the first block of rows was recorded): exit
    130, the rows and metrics of what ran marked interrupted, the figure's title says so."""
    def progress_then_ctrl_c(args, stop_time):
        class Bar:
            def close(self):
                pass
        return Bar(), lambda t: signal.raise_signal(signal.SIGINT)

    drawn = {}
    draw = run_vehicle_cli.plot_vehicle_run

    def plot(*args, **kwargs):
        drawn.update(kwargs)
        return draw(*args, **kwargs)

    monkeypatch.setattr(run_vehicle_cli, "progress_bar", progress_then_ctrl_c)
    monkeypatch.setattr(run_vehicle_cli, "plot_vehicle_run", plot)
    out = tmp_path / "out"
    status = main(["run", "--vehicle", "full", "--fmu-dir", str(vehicle_dir), "--stop-time",
                   "30", "--road", "iso8608-C", "--speed", "20", "--out", str(out)])
    assert status == 130
    said = capsys.readouterr().out
    assert "interrupted at t =" in said
    m = json.loads((out / "metrics.json").read_text())
    assert m["success"] is False and m["message"].startswith("interrupted at t =")
    rows = read_csv(out / "result.csv")
    assert 0 < m["end_time"] < 30 and m["end_time"] == rows["time"][-1]
    assert m["body"]["heave_peak"] == np.max(np.abs(rows["heave"]))
    assert drawn["note"].startswith("INTERRUPTED at t = ") and "of 30 s" in drawn["note"]
    assert (out / "run.png").is_file()


def test_a_vehicle_run_refuses_bad_settings_each_named(tmp_path, capsys):
    out = tmp_path / "out"
    status = main(["run", "--vehicle", "full", "--from", "metrics.json", "--road",
                   "no-such-road", "--set", "Gamma=-1", "--set", "plant.m_bodyy=1", "--out",
                   str(out)])
    assert status == 2
    err = capsys.readouterr().err
    for part in ("--from metrics.json: not a metrics.json", "no-such-road", "Gamma"):
        assert part in err, err
    assert not out.exists()
    status = main(["run", "--vehicle", "full", "--set", "plant.m_bodyy=1", "--format", "npz",
                   "--out", str(out)])
    assert status == 2
    assert "m_bodyy" in capsys.readouterr().err and not out.exists()
    empty = tmp_path / "no-fmus"
    empty.mkdir()
    assert main(["run", "--vehicle", "full", "--fmu-dir", str(empty), "--out", str(out)]) == 2
    assert "VehicleRidePlant.fmu" in capsys.readouterr().err and not out.exists()


def test_a_vehicle_run_past_its_sampled_road_holds_each_wheels_last_height(tmp_path,
                                                                          vehicle_dir,
                                                                          capsys):
    # The Belgian block is 10 m long: 0.8 s at 12.5 m/s for the front wheels, 0.224 s
    # (the wheelbase) more for the rear ones. Past it, "hold" keeps each wheel's last height.
    args = ["run", "--vehicle", "full", "--controller", "passive", "--road", "belgian-block",
            "--speed", "12.5", "--stop-time", "1.5", "--fmu-dir", str(vehicle_dir)]
    assert main([*args, "--out", str(tmp_path / "refused")]) == 2
    assert "belgian" in capsys.readouterr().err.lower()
    out = tmp_path / "held"
    assert main([*args, "--road-past-end", "hold", "--out", str(out)]) == 0, \
        capsys.readouterr().err
    rows = read_csv(out / "result.csv")
    assert rows["time"][-1] == pytest.approx(1.5)
    for corner in ("fl", "fr", "rl", "rr"):
        z = rows[f"road_height_{corner}"]
        held = z[rows["time"] >= 1.1]  # past the end for every wheel
        assert np.all(held == held[0]) and np.any(z[rows["time"] < 0.7] != held[0]), corner
    settings = json.loads((out / "metrics.json").read_text())["settings"]
    assert settings["road_past_end"] == {"value": "hold", "source": "option"}


def test_a_vehicle_run_repeated_from_its_metrics_json_is_bitwise_identical(tmp_path,
                                                                          vehicle_dir):
    first = tmp_path / "first"
    assert main(["run", "--vehicle", "full", "--fmu-dir", str(vehicle_dir), "--road",
                 "iso8608-C", "--speed", "15", "--seed", "4", "--stop-time", "0.4",
                 "--delay", "0.02", "--set", "Gamma=80", "--set", "plant.heave_0=0.02",
                 "--no-plot", "-q", "--out", str(first)]) == 0
    again = tmp_path / "again"  # no --vehicle: the recorded run's model
    assert main(["run", "--from", str(first / "metrics.json"), "--fmu-dir", str(vehicle_dir),
                 "-q", "--out", str(again)]) == 0
    assert (again / "result.csv").read_bytes() == (first / "result.csv").read_bytes()
    one, two = (json.loads((d / "metrics.json").read_text()) for d in (first, again))
    assert two["settings"]["road"] == {"value": "iso8608-C",
                                       "source": f"--from {first / 'metrics.json'}"}
    assert two["settings"]["vehicle"]["value"] == "full"
    assert two["body"] == one["body"]
    corner = two["parameters"]["controller"]["rl"]
    assert corner["Gamma"] == {"value": 80.0, "source": f"--from {first / 'metrics.json'}"}
    assert corner["L"]["source"] == "default"
    assert two["parameters"]["plant"]["heave_0"]["value"] == 0.02
    # An option beside --from acts, and what follows it follows it again.
    other = tmp_path / "other"
    assert main(["run", "--from", str(first / "metrics.json"), "--fmu-dir", str(vehicle_dir),
                 "--delay", "0.01", "--set", "plant.heave_0=0", "-q", "--out",
                 str(other)]) == 0
    three = json.loads((other / "metrics.json").read_text())
    assert three["settings"]["delay"] == {"value": 0.01, "source": "option"}
    assert three["parameters"]["controller"]["fr"]["tau_nominal"]["value"] == 0.01
    assert three["parameters"]["controller"]["fr"]["Gamma"]["value"] == 80.0
    assert three["parameters"]["plant"]["heave_0"] == {"value": 0.0, "source": "--set"}
    assert read_csv(other / "result.csv")["heave"][0] == 0.0


def test_from_refuses_a_run_of_the_other_model(tmp_path, vehicle_dir, capsys):
    quarter = tmp_path / "quarter"
    assert main(["run", "--fmu-dir", str(vehicle_dir), "--stop-time", "0.05", "--no-plot",
                 "-q", "--out", str(quarter)]) == 0
    recorded = str(quarter / "metrics.json")
    assert main(["run", "--vehicle", "full", "--from", recorded, "--out",
                 str(tmp_path / "o")]) == 2
    assert "it records a quarter-car run" in capsys.readouterr().err
    car = tmp_path / "car"
    assert main(["run", "--vehicle", "full", "--fmu-dir", str(vehicle_dir), "--stop-time",
                 "0.05", "--no-plot", "-q", "--out", str(car)]) == 0
    assert main(["run", "--vehicle", "quarter", "--from", str(car / "metrics.json"), "--out",
                 str(tmp_path / "o")]) == 2
    assert "it records a --vehicle full run" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_the_fmi3_vehicle_runs_as_the_fmi2_one(tmp_path, vehicle_dir, native3_fmus):
    """``--fmi 3``: the FMI 3.0 vehicle plant and controllers (from the same C cores through
    the FMI 3.0 wrapper) give the FMI 2.0 run's rows bit for bit."""
    fmi3 = tmp_path / "prebuilt" / "native-fmi3"
    fmi3.mkdir(parents=True)
    (fmi3 / "SuspensionController.fmu").symlink_to(native3_fmus["SuspensionController"])
    build_vehicle_fmu(fmi3, flavour="native", fmi=3)
    runs = {}
    for fmi, folder in (("2", vehicle_dir), ("3", fmi3.parent)):
        runs[fmi] = tmp_path / f"fmi{fmi}"
        assert main(["run", "--vehicle", "full", "--fmu-dir", str(folder), "--fmus", "native",
                     "--fmi", fmi, "--road", "iso8608-C", "--speed", "15", "--stop-time",
                     "0.5", "--delay", "0.02", "--no-plot", "-q", "--out",
                     str(runs[fmi])]) == 0
    two, three = (read_csv(runs[f] / "result.csv") for f in ("2", "3"))
    assert list(two) == list(three)
    for name in two:
        np.testing.assert_array_equal(three[name], two[name], err_msg=name)
    fmus = json.loads((runs["3"] / "metrics.json").read_text())["provenance"]["fmus"]
    assert "native-fmi3" in fmus["VehicleRidePlant"]["path"]
    assert main(["run", "--vehicle", "full", "--fmu-dir", str(vehicle_dir), "--fmus", "native",
                 "--fmi", "3", "--out", str(tmp_path / "o")]) == 2
