r"""Frequency response (transmissibility) of the closed loop, measured through the FMUs.

Method: stepped sines. For every excitation frequency one co-simulation run of the plant
and the controller FMUs through the project's master (:func:`cosim.engine.master.run`,
the configured input delay included) on the road :math:`z_r(t) = A \sin(2\pi f t)`,
starting at rest (plant parameter ``x1_0 = 0``, every state zero). The first
:math:`T_{settle}` seconds are discarded (the transient); the response is then analysed
over a window of exactly :math:`c` periods of :math:`N` samples: the frequency is set to
:math:`f = c / (N h)`, so that :math:`f` falls on a bin of the window's DFT and every
harmonic :math:`m f` on another (no leakage between them). The phasor of a signal
:math:`y` is its single-bin DFT

.. math::  Y = \frac{2}{N} \sum_{n=0}^{N-1} y(t_n)\, e^{-j 2\pi f t_n},

and the gain and phase of an output are :math:`|Y/Z|` and :math:`\arg(Y/Z)`, :math:`Z`
the road height's own phasor (so the road's sampling cancels). Phases are in degrees,
unwrapped along frequency from the lowest one.

Outputs: the body displacement :math:`x_1` [m/m], the body acceleration
:math:`\dot x_2` [(m/s²)/m], the suspension stroke :math:`x_1 - x_3` [m/m] and the
dynamic tire force :math:`F_t + F_b` [N/m]. Two of them jump at the sample instants in a
sampled loop: the tire force through the road's slope, which is constant over each step,
and the body acceleration through the force, held over each step. Such a signal is
sampled as the mean of its one-sided limits (the plant outputs the limit from the left),
the value the Fourier series of a signal with a jump takes there:
:math:`F_k - b_t (v_k - v_{k-1}) / 2` and :math:`\dot x_{2,k} + (D_k - D_{k-1}) / (2 m_s)`,
:math:`v` the road slope and :math:`D` the applied force of the step that starts at
:math:`t_k`. Without it the tire force lags by half a step (4.5° at 25 Hz with h = 1 ms).

What "gain" means for a non-linear or adaptive loop: the first harmonic of the output at
the excitation frequency over the road's amplitude, at that amplitude, from rest, after
:math:`T_{settle}` -- a describing function. It depends on the amplitude (and, for an
adaptive law, on what the adaptation reached in that run); the rest of the output
(harmonics, drift) is left out, and reported as the residue: the share of the output's
variation in the window that the first harmonic does not explain.
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass, field, replace
from pathlib import Path

import control
import numpy as np

from cosim.engine.controllers import controller_parameters, fmu_of, make_controller
from cosim.engine.experiment import Experiment
from cosim.engine.master import run
from cosim.engine.point import RunPoint
from cosim.errors import ConfigurationError, SettingsError
from cosim.interrupts import Interrupted, map_in_processes
from cosim.roads import Road
from fmu_baseline.model import linear_model
from fmu_plant.quarter_car import QuarterCarParameters

#: The outputs, in the order of the CSV columns.
OUTPUTS = ("body_displacement", "body_acceleration", "suspension_stroke", "tire_force")
#: Their units per metre of road height.
UNITS = {"body_displacement": "m/m", "body_acceleration": "(m/s2)/m",
         "suspension_stroke": "m/m", "tire_force": "N/m"}
#: The CSV columns: ``frequency`` [Hz], the gains, then the phases [deg].
COLUMNS = ("frequency", *(f"gain_{o}" for o in OUTPUTS), *(f"phase_{o}" for o in OUTPUTS))
#: Default road amplitude [m]: the plant's cubic spring adds k_sn s^2 / k_s < 1e-5 to the
#: stiffness at the strokes it gives (below 2 cm), so the plant is linear to 1e-5.
DEFAULT_AMPLITUDE = 0.005
#: Default range [Hz] and number of frequencies (log-spaced).
DEFAULT_RANGE = (0.5, 25.0)
DEFAULT_POINTS = 25
#: Default transient discarded [s]. The passive body mode decays in 0.48 s, the slowest LQR
#: pole in 0.53 s; the paper's controller has a lightly damped mode near 3.5 Hz, whose
#: transient leaves a residue of up to 24 % in the window after 4 s and 0.5 % after 8 s.
DEFAULT_SETTLE = 8.0
#: The analysis window holds at least this many periods and lasts at least this long [s].
MIN_CYCLES = 3
MIN_WINDOW = 2.0


@dataclass(frozen=True)
class SineRoad(Road):
    """:math:`z_r(t) = A \\sin(2 \\pi f t)`."""

    amplitude: float
    frequency: float

    @property
    def name(self) -> str:
        return f"sine {self.frequency:.6g} Hz, {self.amplitude:g} m"

    def height(self, t):
        return self.amplitude * np.sin(2.0 * np.pi * self.frequency * np.asarray(t, float))


@dataclass(frozen=True)
class Excitation:
    """One stepped-sine run: the exact frequency, the settle samples and the window."""

    frequency: float
    """f = cycles / (samples h) [Hz]."""
    cycles: int
    samples: int
    """N, the window length in steps."""
    start: int
    """The window's first row (the settle time in steps)."""
    step: float

    @property
    def stop_time(self) -> float:
        return (self.start + self.samples) * self.step


def excitation(target: float, step: float, settle: float = DEFAULT_SETTLE) -> Excitation:
    """The :class:`Excitation` nearest the frequency ``target`` [Hz] whose window of whole
    periods is a whole number of steps."""
    cycles = max(MIN_CYCLES, math.ceil(target * MIN_WINDOW))
    samples = round(cycles / (target * step))
    return Excitation(frequency=cycles / (samples * step), cycles=cycles, samples=samples,
                      start=max(1, math.ceil(settle / step - 1e-9)), step=step)


@dataclass(frozen=True)
class Setup:
    """What a frequency response is measured with (the defaults of the command)."""

    amplitude: float = DEFAULT_AMPLITUDE
    frequency_range: tuple[float, float] = DEFAULT_RANGE
    points: int = DEFAULT_POINTS
    settle: float = DEFAULT_SETTLE
    delay: float = 0.04
    step: float = 0.001
    plant_parameters: dict = field(default_factory=dict)
    """Plant FMU parameters; ``x1_0`` is always 0 (from rest)."""

    def problems(self) -> list[str]:
        lo, hi = self.frequency_range
        problems = []
        if not (math.isfinite(self.amplitude) and self.amplitude > 0):
            problems.append(f"The road amplitude must be a finite number > 0 m, got "
                            f"{self.amplitude!r}.")
        if not (0 < lo <= hi < math.inf):
            problems.append(f"The frequency range must satisfy 0 < low <= high, got "
                            f"{self.frequency_range!r}.")
        elif hi * self.step > 0.1:
            problems.append(f"The highest frequency {hi:g} Hz has fewer than 10 steps of "
                            f"{self.step:g} s per period.")
        if not (isinstance(self.points, int) and self.points >= 1):
            problems.append(f"The number of frequencies must be an integer >= 1, got "
                            f"{self.points!r}.")
        if not (math.isfinite(self.settle) and self.settle >= 0):
            problems.append(f"The settle time must be a finite number >= 0 s, got "
                            f"{self.settle!r}.")
        return problems

    def excitations(self) -> list[Excitation]:
        lo, hi = self.frequency_range
        targets = np.geomspace(lo, hi, self.points) if self.points > 1 else [lo]
        return [excitation(float(f), self.step, self.settle) for f in targets]

    def plant(self) -> QuarterCarParameters:
        """The plant's parameters (for the sampling corrections and the linear model)."""
        return replace(QuarterCarParameters(), **{**self.plant_parameters, "x1_0": 0.0})


def phasor(values: np.ndarray, ex: Excitation) -> complex:
    """The single-bin DFT of the window of ``values`` (rows ``start .. start + N - 1``)."""
    n = np.arange(ex.start, ex.start + ex.samples)
    window = values[ex.start:ex.start + ex.samples]
    return complex(2.0 / ex.samples * np.sum(window * np.exp(-2j * np.pi * ex.frequency * n *
                                                             ex.step)))


def residue(values: np.ndarray, ex: Excitation, y: complex) -> float:
    """RMS of the window minus its mean and its first harmonic, over the RMS of the first."""
    n = np.arange(ex.start, ex.start + ex.samples)
    window = values[ex.start:ex.start + ex.samples]
    fit = np.real(y * np.exp(2j * np.pi * ex.frequency * n * ex.step))
    rest = window - window.mean() - fit
    return float(np.sqrt(np.mean(rest**2)) / max(abs(y) / math.sqrt(2.0), 1e-300))


def sampled_outputs(signals: dict, plant: QuarterCarParameters) -> dict[str, np.ndarray]:
    """The four outputs at the sample instants, the jumping ones as the mean of their
    one-sided limits (module docstring); the first row keeps its left limit."""
    out = {name: np.asarray(signals[name], float).copy() for name in OUTPUTS}
    slope, force = signals["road_velocity"], signals["actuator_force_delayed"]
    out["tire_force"][1:] -= 0.5 * plant.b_t * (slope[1:] - slope[:-1])
    out["body_acceleration"][1:] += 0.5 * (force[1:] - force[:-1]) / plant.m_s
    return out


@dataclass(frozen=True)
class Measurement:
    """One controller at one excitation: the phasor of each output over the road's."""

    controller: str
    excitation: Excitation
    response: dict
    """Output -> complex gain Y/Z."""
    residue: dict
    """Output -> residue (module docstring)."""
    message: str


def measure(task: tuple) -> Measurement:
    """One stepped-sine run (a process-pool task): ``(controller, parameters, excitation,
    setup, fmus)``."""
    name, parameters, ex, setup, fmus = task
    road = SineRoad(setup.amplitude, ex.frequency)
    experiment = Experiment(road=road, stop_time=ex.stop_time, step=setup.step,
                            delay=setup.delay)
    controller = make_controller(name, fmus, setup.delay,
                                 parameters if name != "passive" else None)
    result = run(fmus["QuarterCarPlant"], experiment, controller=controller,
                 plant_parameters={**setup.plant_parameters, "x1_0": 0.0},
                 controller_outputs=[])
    if not result.success or result.diverged or len(result.time) < ex.start + ex.samples:
        return Measurement(name, ex, {o: complex(math.nan, math.nan) for o in OUTPUTS},
                           {o: math.nan for o in OUTPUTS}, result.message)
    z = phasor(result["road_height"], ex)
    outputs = sampled_outputs(result.signals, setup.plant())
    phasors = {o: phasor(outputs[o], ex) for o in OUTPUTS}
    return Measurement(name, ex, {o: y / z for o, y in phasors.items()},
                       {o: residue(outputs[o], ex, y) for o, y in phasors.items()},
                       result.message)


@dataclass
class FrequencyResponse:
    """The measured response of one controller: a row per frequency."""

    controller: str
    frequency: np.ndarray
    gain: dict
    """Output -> gains."""
    phase: dict
    """Output -> phases [deg], unwrapped along frequency."""
    residue: dict
    messages: list[str]

    @classmethod
    def from_measurements(cls, controller: str, measurements: list[Measurement]):
        ms = sorted(measurements, key=lambda m: m.excitation.frequency)
        gain = {o: np.array([abs(m.response[o]) for m in ms]) for o in OUTPUTS}
        phase = {}
        for o in OUTPUTS:
            angle = np.angle([m.response[o] for m in ms])
            ok = np.isfinite(angle)
            angle[ok] = np.unwrap(angle[ok])
            phase[o] = np.degrees(angle)
        return cls(controller, np.array([m.excitation.frequency for m in ms]), gain, phase,
                   {o: np.array([m.residue[o] for m in ms]) for o in OUTPUTS},
                   [m.message for m in ms])

    def rows(self) -> list[list[float]]:
        return [[float(self.frequency[i]), *(float(self.gain[o][i]) for o in OUTPUTS),
                 *(float(self.phase[o][i]) for o in OUTPUTS)]
                for i in range(len(self.frequency))]

    def write_csv(self, path: str | Path) -> Path:
        """``frequency``, ``gain_*``, ``phase_*`` (:data:`COLUMNS`), one row per frequency."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        with path.open("w", newline="") as fh:
            writer = csv.writer(fh, quoting=csv.QUOTE_NONNUMERIC)
            writer.writerow(COLUMNS)
            writer.writerows(self.rows())
        return path


def controller_settings(names: list[str], settings: dict, delay: float) -> dict[str, dict]:
    """``{name: FMU parameters}`` of the controllers ``names``, each with ``settings`` (but
    passive, which takes none). Every setting is checked against each controller's FMU --
    names, types, ranges, the FMU's own check (:meth:`cosim.engine.point.RunPoint.
    controller_problems`) -- before any FMU is built; the LQR is designed here once."""
    problems, out = [], {}
    for name in dict.fromkeys(names):
        if fmu_of(name) is None:
            out[name] = {}
            continue
        point = RunPoint(controller=name, delay=delay, parameters=tuple(settings.items()))
        found = point.controller_problems()
        problems += found
        if not found:
            out[name] = controller_parameters(name, delay, settings)
    if problems:
        raise SettingsError(problems, "The controllers' settings")
    return out


def measure_all(controllers: dict[str, dict], setup: Setup, fmus: dict,
                workers: int | None = None) -> dict[str, FrequencyResponse]:
    """The frequency response of each controller ``{name: FMU parameters}``
    (:func:`controller_settings`): one run per controller and frequency, ``workers``
    processes at a time (default: the cores). Ctrl-C raises
    :class:`cosim.interrupts.Interrupted` whose ``done`` holds the responses of the
    frequencies measured."""
    problems = setup.problems()
    if problems:
        raise ConfigurationError(" ".join(problems))
    fmus = {k: str(v) for k, v in fmus.items()}
    tasks = [(name, parameters, ex, setup, fmus) for name, parameters in controllers.items()
             for ex in setup.excitations()]
    workers = workers or os.cpu_count() or 1
    try:
        results = map_in_processes(measure, tasks, workers,
                                   was_interrupted=lambda m: m.message.startswith("interrupted"))
    except Interrupted as exc:  # Ctrl-C: the responses of the frequencies measured
        exc.done = _responses(controllers, [m for m in exc.done if m is not None])
        raise
    return _responses(controllers, results)


def _responses(controllers, measurements: list[Measurement]) -> dict[str, FrequencyResponse]:
    return {name: FrequencyResponse.from_measurements(
        name, [m for m in measurements if m.controller == name]) for name in controllers}


def passive_linear_response(plant: QuarterCarParameters,
                            frequency: np.ndarray) -> dict[str, np.ndarray]:
    """The complex transmissibility of the passive car's linearised model (python-control),
    output -> H(j 2 pi f): state xi = [x1 - x3, x2, x3 - z_r, x4] driven by the road
    velocity, plus the road height's direct part."""
    A, _, E = linear_model(plant.m_s, plant.m_u, plant.b_s, plant.k_s, plant.k_t, plant.b_t)
    C = np.array([[1.0, 0.0, 1.0, 0.0], A[1], [1.0, 0.0, 0.0, 0.0],
                  [0.0, 0.0, plant.k_t, plant.b_t]])
    D = np.array([[0.0], [0.0], [0.0], [-plant.b_t]])
    per_velocity = control.ss(A, E, C, D)(2j * np.pi * np.asarray(frequency, float))
    s = 2j * np.pi * np.asarray(frequency, float)
    direct = np.array([1.0, 0.0, 0.0, 0.0])  # x1 = stroke + deflection + z_r
    return {o: np.asarray(per_velocity[i, 0]) * s + direct[i] for i, o in enumerate(OUTPUTS)}
