r"""FMI cross-check artefacts of the project's FMUs: ``cosim crosscheck --out DIR``.

For every FMU the command writes ``DIR/<Model>/`` with the files the FMI
Cross-Check rules (version 4.1, section 9.1.4 and appendix B) ask of an
exporting tool, so that another importer can verify itself against ours:

``<Model>.fmu``
    The FMU, built from source.
``<Model>_in.csv``
    The input signals (FMUs with inputs only): ``"time"`` then every input
    variable, one row per communication point; importers interpolate linearly
    between rows (which, at the reference step, returns the rows themselves).
``<Model>_ref.csv``
    The reference outputs at the communication points, computed by the
    project's own code, at most 10 variables, ``"time"`` first, from
    ``StartTime`` to ``StopTime``; under 1 MB.
``<Model>_ref.opt``
    ``StartTime``, ``StopTime``, ``StepSize``, ``RelTol`` (``key, value`` lines).
``README.md``
    What the experiment is and how the reference was computed.

CSV format of the rules: comma separator, double-quoted names in the first
line, unquoted C floating-point literals (``%.16g``), time increasing.

The experiment is the project's default run shortened to :data:`STOP_TIME`:
bump road, tau = 40 ms, h = 1 ms, the controller at its defaults (the paper's
``ft`` law, ``tau_nominal`` = 40 ms), the plant at its defaults (x1(0) = 0.06 m).
Every FMU runs with its default parameters, so an importer needs no settings.

* QuarterCarPlant: inputs from the closed-loop run of the project's master
  (the delayed force U(t - tau), the road height and slope); reference: the
  plant core (:class:`fmu_plant.quarter_car.QuarterCar`) driven directly with
  them -- the master's plant outputs, except at t = 0, where the FMU's initial
  tire force is computed with the road slope of row 0.
* SuspensionController: inputs are the plant's x1, x2, dx2/dt of that run;
  reference: the controller core (:class:`fmu_controller.core.AdaptiveSuspensionController`)
  driven directly in Python with the same inputs -- the output at t_k+1 is the
  result of the step from t_k, whose inputs are the row t_k.
* BaselineController: inputs are the plant's x1, x2, x3, x4 and tire force of that run;
  reference: the baseline core (:class:`fmu_baseline.core.BaselineCore`, its defaults: LQR
  with the state predictor) driven directly with the same inputs, row by row as above.
* RoadPlayer: no inputs; reference: :class:`fmu_road.road_profile.RoadProfile`.
* InputDelay: input is the controller's command U(t_k); reference:
  :class:`fmu_common.delay_line.DelayLine` with delay tau - h.
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import numpy as np

from cosim import defaults
from cosim.build.fmus import FMU_SOURCES, build_all
from cosim.engine.controllers import make_controller
from cosim.engine.experiment import Experiment
from cosim.engine.master import run
from cosim.roads import BumpRoad
from fmu_baseline.baseline_controller_slave import BaselineController
from fmu_baseline.core import BaselineCore
from fmu_baseline.parameters import BaselineParameters
from fmu_common.delay_line import DelayLine
from fmu_controller.core import AdaptiveSuspensionController
from fmu_controller.parameters import ControllerParameters
from fmu_plant.quarter_car import QuarterCar, QuarterCarParameters
from fmu_road.road_profile import RoadPlayerParameters, RoadProfile

#: Length of the cross-check experiment [s] (5 s of 1 ms rows would exceed the 1 MB limit).
STOP_TIME = 2.0
STEP = defaults.STEP
DELAY = defaults.DELAY
#: Relative tolerance written into the .opt files (the FMUs are fixed-step: informative).
REL_TOL = 1e-4
#: Largest CSV file the rules allow [bytes].
MAX_CSV_BYTES = 1_000_000

CONTROLLER_OUTPUTS = ("actuator_force", "actuator_force_rate", "S", "r", "e_u",
                      "regression_target", "W_norm", "O_norm")
PLANT_INPUTS = ("actuator_force", "road_height", "road_velocity")
SENSORS = ("body_displacement", "body_velocity", "body_acceleration")
BASELINE_INPUTS = tuple(v.name for v in BaselineController.VARIABLES if v.causality == "input")
BASELINE_OUTPUTS = tuple(v.name for v in BaselineController.VARIABLES if v.causality == "output")


def write_csv(path: Path, time, columns: dict) -> Path:
    """A CSV file in the cross-check format (quoted header, ``time`` first, ``%.16g``)."""
    names = ["time", *columns]
    data = np.column_stack([time, *columns.values()])
    with open(path, "w", newline="\n") as f:
        f.write(",".join(f'"{n}"' for n in names) + "\n")
        for row in data:
            f.write(",".join(f"{v:.16g}" for v in row) + "\n")
    return path


def write_opt(path: Path, start: float, stop: float, step: float,
              rel_tol: float = REL_TOL) -> Path:
    path.write_text(f"StartTime, {start!r}\nStopTime, {stop!r}\nStepSize, {step!r}\n"
                    f"RelTol, {rel_tol!r}\n")
    return path


def _closed_loop(fmus: dict[str, Path]):
    experiment = Experiment(road=BumpRoad(), stop_time=STOP_TIME, step=STEP, delay=DELAY)
    result = run(fmus["QuarterCarPlant"], experiment,
                 controller=make_controller("ft", fmus["SuspensionController"], DELAY),
                 controller_outputs=[])
    if not result.success:
        raise RuntimeError(f"The reference run failed: {result.message}")
    return result


def controller_reference(time, sensors: dict, coupling_delay_steps: int = 1) -> dict:
    """The controller FMU's outputs at ``time``, from the core driven directly.

    Row 0 holds the values after initialisation (U = 0, no step yet); row k+1 the
    outputs of the step from ``time[k]`` with the sensors of row k.
    """
    params = ControllerParameters()
    core = AdaptiveSuspensionController(
        params.replace(tau_nominal=params.tau_nominal + coupling_delay_steps * STEP),
        step_size=STEP, start_time=float(time[0]))
    out = {name: np.zeros(len(time)) for name in CONTROLLER_OUTPUTS}
    x = np.column_stack([sensors[n] for n in SENSORS])
    for k in range(len(time) - 1):
        core.step(*x[k], STEP)
        for name, value in (("actuator_force", core.U), ("actuator_force_rate", core.Udot),
                            ("S", core.S), ("r", core.r), ("e_u", core.e_u),
                            ("regression_target", core.V), ("W_norm", core.W_norm),
                            ("O_norm", core.O_norm)):
            out[name][k + 1] = value
    return out


def baseline_reference(time, inputs: dict) -> dict:
    """The BaselineController FMU's outputs at ``time``, from its core at the defaults
    driven directly (row 0: after initialisation, all 0; row k+1: after the step from
    ``time[k]`` with the inputs of row k)."""
    core = BaselineCore(BaselineParameters(), step_size=STEP, start_time=float(time[0]))
    out = np.zeros((len(time), len(BASELINE_OUTPUTS)))
    x = np.column_stack([inputs[n] for n in BASELINE_INPUTS])
    for k in range(len(time) - 1):
        core.step(*x[k], STEP)
        out[k + 1] = core.diagnostics()
    return dict(zip(BASELINE_OUTPUTS, out.T))


def plant_reference(inputs: dict) -> dict:
    """The plant FMU's outputs from the core driven directly with ``inputs`` (by row).

    Row 0 holds the outputs after initialisation with the inputs of row 0 (the road
    slope enters the tire force); row k+1 those after the step from row k, computed
    with the inputs of row k.
    """
    car = QuarterCar(QuarterCarParameters())
    u = np.column_stack([inputs[n] for n in PLANT_INPUTS])
    rows = []
    for k in range(len(u)):
        car.force, car.road_height, car.road_velocity = map(float, u[k])
        if k == 0:
            rows.append(car.outputs())
        if k == len(u) - 1:
            break
        car.advance(STEP)
        rows.append(car.outputs())
    return {name: np.array([r[name] for r in rows]) for name in rows[0]}


def write_crosscheck(out_dir: str | Path, fmus: dict[str, Path] | None = None) -> dict[str, Path]:
    """Write the artefacts of every FMU into ``out_dir``; return ``{model: folder}``."""

    out_dir = Path(out_dir)
    with tempfile.TemporaryDirectory(prefix="cosim_xc_") as tmp:
        fmus = dict(fmus) if fmus else build_all(Path(tmp) / "fmus")
        result = _closed_loop(fmus)
        t = result.time
        n = len(t)
        s = result.signals
        written = {}

        def folder(model: str) -> Path:
            d = out_dir / model
            d.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(fmus[model], d / f"{model}.fmu")
            write_opt(d / f"{model}_ref.opt", float(t[0]), float(t[-1]), STEP)
            written[model] = d
            return d

        # plant: the master's inputs and outputs of the closed loop
        d = folder("QuarterCarPlant")
        inputs = {"actuator_force": s["actuator_force_delayed"], "road_height": s["road_height"],
                  "road_velocity": s["road_velocity"]}
        write_csv(d / "QuarterCarPlant_in.csv", t, inputs)
        write_csv(d / "QuarterCarPlant_ref.csv", t, plant_reference(inputs))

        # controller: the plant's sensors in, the core's outputs as reference
        d = folder("SuspensionController")
        sensors = {k: s[k] for k in SENSORS}
        write_csv(d / "SuspensionController_in.csv", t, sensors)
        write_csv(d / "SuspensionController_ref.csv", t, controller_reference(t, sensors))

        # baseline controller: the plant's state and tire force in, the core's outputs out
        d = folder("BaselineController")
        state = {k: s[k] for k in BASELINE_INPUTS}
        write_csv(d / "BaselineController_in.csv", t, state)
        write_csv(d / "BaselineController_ref.csv", t, baseline_reference(t, state))

        # road player: no inputs
        d = folder("RoadPlayer")
        road = RoadProfile(RoadPlayerParameters(step_size=STEP), float(t[0]))
        samples = np.array([road.sample(k) for k in range(n)])
        write_csv(d / "RoadPlayer_ref.csv", t, {"road_height": samples[:, 0],
                                                 "road_velocity": samples[:, 1]})

        # input delay: the command in, delayed by tau (its default) out
        d = folder("InputDelay")
        command = s["actuator_force"]
        write_csv(d / "InputDelay_in.csv", t, {"u": command})
        line = DelayLine(DELAY - STEP, STEP)
        delayed = np.zeros(n)
        for k in range(n - 1):
            delayed[k + 1] = line.push(float(command[k]))
        write_csv(d / "InputDelay_ref.csv", t, {"u_delayed": delayed})

        for model, d in written.items():
            (d / "README.md").write_text(_readme(model))
        missing = sorted(set(FMU_SOURCES) - set(written))
        if missing:
            raise RuntimeError(f"No cross-check artefacts for {missing}.")
    return written


def _readme(model: str) -> str:
    doc = __doc__.split("* QuarterCarPlant:", 1)[1]
    return (f"# {model}: FMI cross-check artefacts\n\n"
            f"Written by `cosim crosscheck` (ft-suspension-cosim). FMI 2.0 co-simulation, "
            f"linux64, built with pythonfmu 0.7.0: it needs a Python 3 with numpy in the "
            f"importing process (a C/C++ importer: `cosim host-env {model}.fmu`).\n\n"
            f"Experiment: bump road, tau = {DELAY * 1e3:g} ms, fixed step {STEP * 1e3:g} ms, "
            f"0 to {STOP_TIME:g} s, every parameter at its default. Simulate with the step of "
            f"`{model}_ref.opt` and the inputs of `{model}_in.csv` (if present); the outputs "
            f"at each communication point are those after the step that ends there.\n\n"
            f"How the references were computed:\n\n* QuarterCarPlant:{doc}")
