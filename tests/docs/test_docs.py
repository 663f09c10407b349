"""The FMU READMEs list every variable of the interface they document."""

from __future__ import annotations

import pytest
from support.paths import REPO

ROOT = REPO


@pytest.mark.parametrize("module,cls,readme", [
    ("fmu_plant.quarter_car_plant_slave", "QuarterCarPlant", "fmu_plant/README.md"),
    ("fmu_controller.suspension_controller_slave", "SuspensionController",
     "fmu_controller/README.md"),
    ("fmu_road.road_player_slave", "RoadPlayer", "fmu_road/README.md"),
    ("fmu_delay.input_delay_slave", "InputDelay", "fmu_delay/README.md"),
])
def test_readme_interface_table_is_complete(module, cls, readme):
    import importlib

    variables = getattr(importlib.import_module(module), cls).VARIABLES
    text = (ROOT / readme).read_text()
    rows = {line.split("|")[1].strip().strip("`") for line in text.splitlines()
            if line.startswith("| `") and "` … `" not in line}
    # The per-rule weights W_hat[1..64] share one row.
    expected = {v.name for v in variables if not v.name.startswith("W_hat[")}
    assert expected <= rows
    assert all(name in expected or name not in {v.name for v in variables} for name in rows)
    if any(v.name.startswith("W_hat[") for v in variables):
        assert "`W_hat[1]` … `W_hat[64]`" in text


def test_readme_result_table_lists_the_csv_columns_in_order(plant_fmu, controller_fmu):
    import re

    from cosim.engine.controllers import SCALAR_DIAGNOSTICS
    from cosim.engine.experiment import ControllerFMU, Experiment
    from cosim.engine.master import run
    from cosim.roads import BumpRoad

    text = (ROOT / "README.md").read_text()
    start = text.index("## Results")
    table = text[start:text.index("`metrics.json`", start)]
    documented = [name for line in table.splitlines() if line.startswith("| `")
                  for name in re.findall(r"`([^`]+)`", line.split("|")[1])]
    result = run(plant_fmu, Experiment(road=BumpRoad(), stop_time=0.01),
                 controller=ControllerFMU(controller_fmu, {}),
                 controller_outputs=SCALAR_DIAGNOSTICS)
    assert documented[:-2] == ["time", *result.signals]  # then W_hat[1] ... W_hat[64]
    assert documented[-2:] == ["W_hat[1]", "W_hat[64]"]
