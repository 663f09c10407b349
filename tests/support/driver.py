"""Driving an FMU through fmpy's ``FMU2Slave`` directly, for the reliability tests."""

from __future__ import annotations

import math
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

#: fmi2Fatal: what a pythonfmu slave returns for a refused call (it cannot return fmi2Error).
FATAL = 4


class Driver:
    """An FMU extracted once into ``unzip_dir``, instantiated as often as needed, with names
    resolved."""

    def __init__(self, path, unzip_dir: Path):
        self.md = read_model_description(str(path))
        self.dir = extract(str(path), unzipdir=str(unzip_dir))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.outputs = [v.valueReference for v in self.md.modelVariables
                        if v.causality == "output"]

    def new(self, name="inst", init=True, **params):
        fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                        modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        fmu.messages = []
        fmu.instantiate(loggingOn=True)
        if init:
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            for key, value in params.items():
                setter = fmu.setString if isinstance(value, str) else fmu.setReal
                setter([self.vr[key]], [value])
            fmu.exitInitializationMode()
        return fmu


def rss_mb() -> float:
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return math.nan


def drive_plant(driver, fmu, k0, n, h=1e-3):
    """n steps of a sinusoidal force from step k0; the outputs after each step."""
    out = []
    vr_in = [driver.vr[n_] for n_ in ("actuator_force", "road_height", "road_velocity")]
    for k in range(k0, k0 + n):
        fmu.setReal(vr_in, [500.0 * math.sin(0.01 * k), 0.01, 0.0])
        fmu.doStep(k * h, h)
        out.append(fmu.getReal(driver.outputs))
    return out


def drive_controller(driver, fmu, k0, n, h=1e-3):
    """n steps of sinusoidal sensor signals from step k0; the outputs after each step."""
    out = []
    vr_in = [driver.vr[n_] for n_ in ("body_displacement", "body_velocity", "body_acceleration")]
    for k in range(k0, k0 + n):
        fmu.setReal(vr_in, [0.05 * math.cos(0.02 * k), -0.1 * math.sin(0.02 * k),
                            0.3 * math.sin(0.05 * k)])
        fmu.doStep(k * h, h)
        out.append(fmu.getReal(driver.outputs))
    return out
