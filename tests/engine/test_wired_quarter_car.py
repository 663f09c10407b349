"""What the quarter car's tools need of the master for N controllers
(cosim.engine.wired_master.run_wired with cosim.engine.wiring.quarter_car_table, the path
of cosim.engine.point.run_point and cosim.engine.master.run): the column order of its
files, its messages and metadata, progress and accumulators per block, open-loop commands
a block at a time, block_rows, and the BLAS limit made once per process."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.engine import wired_master
from cosim.engine.controllers import make_controller
from cosim.engine.experiment import Experiment, ForceCommand
from cosim.engine.wired_master import run_wired
from cosim.engine.wiring import quarter_car_table
from cosim.errors import ConfigurationError
from cosim.metrics import MetricsAccumulator
from cosim.roads import BumpRoad, make_road

pytestmark = pytest.mark.integration

#: The quarter car's plant outputs in the plant's order (fmu_plant/README.md).
PLANT_OUTPUTS = ["body_displacement", "body_velocity", "body_acceleration",
                 "wheel_displacement", "wheel_velocity", "suspension_stroke", "tire_force",
                 "tire_load_ratio"]
#: The master's own columns, in the order of the quarter car's result files.
MASTER_COLUMNS = ["road_height", "road_velocity", "actuator_force_delayed",
                  "actuator_force_delayed_rate", "actuator_force"]


def _run(fmus, controller=None, delay=0.02, stop_time=0.3, road=None, **options):
    experiment = Experiment(road=road or make_road("bump"), stop_time=stop_time, delay=delay)
    table = quarter_car_table(fmus["QuarterCarPlant"], experiment.road, delay, controller,
                              diagnostics=options.pop("diagnostics", None))
    return run_wired(table, experiment, **options)


def test_the_columns_are_in_the_order_of_the_quarter_cars_files(native_fmus):
    """The outputs a controller senses first (in the plant's order), then the other plant
    outputs, the road pair, the forces, the diagnostics; passive: the paper's sensors."""
    ft = _run(native_fmus, make_controller("ft", native_fmus, 0.02), diagnostics=["S", "e_u"])
    assert list(ft.signals) == PLANT_OUTPUTS + MASTER_COLUMNS + ["S", "e_u"]
    skyhook = _run(native_fmus, make_controller("skyhook", native_fmus, 0.02),
                   diagnostics=[])
    sensed = ["body_displacement", "body_velocity", "wheel_displacement", "wheel_velocity",
              "tire_force"]
    assert list(skyhook.signals) == \
        sensed + [n for n in PLANT_OUTPUTS if n not in sensed] + MASTER_COLUMNS
    assert list(_run(native_fmus).signals) == PLANT_OUTPUTS + MASTER_COLUMNS


def test_the_messages_and_metadata_are_the_quarter_cars(native_fmus):
    diverged = run_wired(
        quarter_car_table(native_fmus["QuarterCarPlant"], BumpRoad(), 0.0,
                          ForceCommand(lambda t: 2e5 * t, name="push")),
        Experiment(road=BumpRoad(), stop_time=1.0, delay=0.0))
    assert diverged.diverged and diverged.success
    assert diverged.message == (f"diverged at t = {diverged.time[-1]:.6g} s: |body "
                                f"displacement| or |suspension stroke| exceeded 1 m")
    assert diverged.metadata["controller"] == "push" and diverged.metadata["delay"] == 0.0
    ft = _run(native_fmus, make_controller("ft", native_fmus, 0.02))
    assert (ft.metadata["controller"], ft.metadata["delay"]) == ("ft", 0.02)
    assert ft.metadata["controllers"] == {"controller": "ft"}


class _HoleAt(BumpRoad):
    """The bump with no height from ``at`` seconds on."""

    def __init__(self, at: float):
        super().__init__()
        self.at, self.name = at, "holed-bump"

    def height(self, t):
        t = np.asarray(t, dtype=float)
        return np.where(t < self.at - 1e-9, super().height(t), math.nan)


def test_a_road_without_height_is_named_and_a_non_finite_command_stops_at_its_row(
        native_fmus):
    holed = _run(native_fmus, road=_HoleAt(0.2))
    assert not holed.success
    assert holed.message == "the road holed-bump has a non-finite height at t = 0.199 s " \
                            "or the next step"
    nan_later = ForceCommand(lambda t: np.where(t > 0.1005, math.nan, 100.0), name="nan")
    later = _run(native_fmus, nan_later)
    assert later.message == "non-finite value of actuator_force at t = 0.101 s"
    assert len(later.time) == 102 and later.diverged
    # A command without a value at t0 keeps the first row only, as a later one would.
    first = _run(native_fmus, ForceCommand(lambda t: np.full_like(t, math.nan), name="nan"))
    assert first.message == "non-finite value of actuator_force at t = 0 s"
    assert len(first.time) == 1 and np.isnan(first["actuator_force_delayed"][0])
    passive = _run(native_fmus, stop_time=0.01)
    for name in PLANT_OUTPUTS + ["road_height"]:  # the initial state, as any run starts
        assert first[name][0] == passive[name][0], name


def test_progress_accumulators_and_metrics_every_block(native_fmus):
    seen, fed = [], []

    class Count:
        def update(self, time, chunk):
            fed.append((time[0], len(time), chunk.shape[1]))

    result = _run(native_fmus, make_controller("ft", native_fmus, 0.02), stop_time=0.5,
                  block_rows=128, keep_in_memory=False, progress=seen.append,
                  accumulators=lambda columns: [Count()], metrics=MetricsAccumulator)
    assert result.success and len(result.time) == 0
    assert [n for _, n, _ in fed] == [128, 128, 128, 117]  # 501 rows in blocks of 128
    assert fed[1][0] == pytest.approx(0.128) and fed[0][2] == len(result.signals)
    assert seen == pytest.approx([0.127, 0.255, 0.383, 0.5])
    assert result.metrics["end_time"] == pytest.approx(0.5) and result.metrics["success"]
    assert math.isfinite(result.metrics["body_acceleration_rms"])
    assert _run(native_fmus).metrics == {}  # no metrics asked for


def test_an_open_loop_command_is_computed_a_block_at_a_time(native_fmus):
    sizes = []

    def command(t):
        sizes.append(len(t))
        return 300.0 * np.sin(9.0 * t)

    blocks = _run(native_fmus, ForceCommand(command), stop_time=0.5, block_rows=100)
    assert max(sizes) <= 101 and sum(sizes) == 501 + 4  # each block and the point after
    whole = _run(native_fmus, ForceCommand(command), stop_time=0.5)
    for name in whole.signals:
        np.testing.assert_array_equal(blocks[name], whole[name], err_msg=name)
    np.testing.assert_array_equal(whole["actuator_force"], 300.0 * np.sin(9.0 * whole.time))


@pytest.mark.parametrize("rows", [0, -3, 2.5, True, "8"])
def test_block_rows_must_be_a_positive_integer(native_fmus, rows):
    with pytest.raises(ConfigurationError, match="block_rows must be an integer >= 1"):
        _run(native_fmus, block_rows=rows)


def test_the_blas_limit_looks_through_the_libraries_once(native_fmus, monkeypatch):
    made = []
    real = wired_master.ThreadpoolController

    def counting():
        made.append(1)
        return real()

    monkeypatch.setattr(wired_master, "ThreadpoolController", counting)
    monkeypatch.setattr(wired_master, "_BLAS", [None, -1])
    for _ in range(3):
        assert _run(native_fmus, stop_time=0.01).success
    assert len(made) == 1
