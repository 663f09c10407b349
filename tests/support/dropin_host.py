"""A small FMI host built on fmpy's ``FMU2Slave`` alone, run by the drop-in tests in fresh
processes outside the repository (it imports nothing of the project).

    python dropin_host.py open-loop OUT.npy FMU [FMU ...]
        Controller FMUs, all instantiated first, stepped interleaved with the same sensor
        signal; OUT holds one row of actuator_force values per FMU.
    python dropin_host.py wheels OUT.npz FMU
        Four instances of one controller FMU (one per wheel, four sensor signals): each
        alone, the four interleaved in one thread, and the four stepped from four threads.
    python dropin_host.py replay-plant DATA.npz OUT.npy FMU
    python dropin_host.py replay-controller DATA.npz OUT.npy FMU
        One FMU alone, fed the inputs a closed-loop run gave it (DATA), its outputs saved.
    python dropin_host.py lifecycle FMU [FMU ...]
        Every FMU instantiated, initialised, stepped 100 times, terminated and freed.
    python dropin_host.py modules OUT.json FMU
        The names the FMU adds to sys.modules, and where they were loaded from.
    python dropin_host.py fatal-free FMU NAME VALUE
        A parameter refused at exitInitializationMode (fmi2Fatal), the instance freed, a
        garbage collection, then a fresh instance stepped 100 times and freed.

``--preimport DIR`` (before the command) first imports every package in DIR, as a host
that has its own packages of the same names would.
"""

from __future__ import annotations

import json
import math
import os
import sys
import threading

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

STEP = 1e-3
N_STEPS = 200
SENSORS = ("body_displacement", "body_velocity", "body_acceleration")
PLANT_INPUTS = ("road_height", "road_velocity", "actuator_force", "actuator_force_rate")


class Loaded:
    """One extracted FMU, instantiated as often as needed."""

    def __init__(self, path: str):
        self.path = path
        self.md = read_model_description(path)
        self.dir = extract(path)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        self.outputs = [v.name for v in self.md.modelVariables if v.causality == "output"]

    def new(self, name: str, parameters: dict | None = None, inputs: dict | None = None):
        fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                        modelIdentifier=self.md.coSimulation.modelIdentifier,
                        instanceName=name)
        fmu.instantiate(loggingOn=False)
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        for key, value in {**(parameters or {}), **(inputs or {})}.items():
            if self.types[key] == "Integer":
                fmu.setInteger([self.vr[key]], [int(value)])
            else:
                fmu.setReal([self.vr[key]], [float(value)])
        fmu.exitInitializationMode()
        return fmu


def sensors(k: int, wheel: int = 0) -> list[float]:
    """A sensor signal per wheel: x1, x2, dx2/dt at step k."""
    phase = 0.7 * wheel
    return [0.05 * math.cos(0.02 * k + phase), -0.1 * math.sin(0.02 * k + phase),
            0.3 * math.sin(0.05 * k + phase)]


def drive(loaded: Loaded, fmu, wheel: int, k: int) -> float:
    fmu.setReal([loaded.vr[n] for n in SENSORS], sensors(k, wheel))
    fmu.doStep(k * STEP, STEP)
    return fmu.getReal([loaded.vr["actuator_force"]])[0]


def open_loop(out: str, paths: list[str]) -> None:
    loaded = [Loaded(p) for p in paths]
    fmus = [ld.new(f"c{i}") for i, ld in enumerate(loaded)]
    forces = np.zeros((len(fmus), N_STEPS))
    for k in range(N_STEPS):
        for i, (ld, fmu) in enumerate(zip(loaded, fmus)):
            forces[i, k] = drive(ld, fmu, 0, k)
    for fmu in fmus:
        fmu.terminate()
        fmu.freeInstance()
    np.save(out, forces)


def wheels(out: str, path: str) -> None:
    loaded = Loaded(path)
    alone = np.zeros((4, N_STEPS))
    for w in range(4):
        fmu = loaded.new(f"alone{w}")
        alone[w] = [drive(loaded, fmu, w, k) for k in range(N_STEPS)]
        fmu.terminate()
        fmu.freeInstance()
    fmus = [loaded.new(f"wheel{w}") for w in range(4)]
    interleaved = np.zeros((4, N_STEPS))
    for k in range(N_STEPS):
        for w, fmu in enumerate(fmus):
            interleaved[w, k] = drive(loaded, fmu, w, k)
    threaded = np.zeros((4, N_STEPS))
    fresh = [loaded.new(f"thread{w}") for w in range(4)]

    def worker(w: int) -> None:
        threaded[w] = [drive(loaded, fresh[w], w, k) for k in range(N_STEPS)]

    threads = [threading.Thread(target=worker, args=(w,)) for w in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for fmu in fmus + fresh:
        fmu.terminate()
        fmu.freeInstance()
    np.savez(out, alone=alone, interleaved=interleaved, threaded=threaded)


def replay(kind: str, data_path: str, out: str, path: str) -> None:
    """Feed one FMU the inputs of a recorded closed loop; save its outputs after each step."""
    data = np.load(data_path, allow_pickle=False)
    loaded = Loaded(path)
    parameters = json.loads(str(data["parameters"]))
    names = PLANT_INPUTS if kind == "plant" else SENSORS
    inputs = data["inputs"]  # one row per step: the values set for that step
    watched = [loaded.vr[n] for n in data["watched"]]
    initial = dict(zip(names, inputs[0])) if kind == "plant" else None
    fmu = loaded.new(kind, parameters, initial)
    rows = [fmu.getReal(watched)]
    for k, values in enumerate(inputs):
        fmu.setReal([loaded.vr[n] for n in names], [float(v) for v in values])
        fmu.doStep(k * STEP, STEP)
        rows.append(fmu.getReal(watched))
    fmu.terminate()
    fmu.freeInstance()
    np.save(out, np.array(rows))


def lifecycle(paths: list[str]) -> None:
    loaded = [Loaded(p) for p in paths]
    fmus = [ld.new(f"i{i}") for i, ld in enumerate(loaded)]
    for k in range(100):
        for fmu in fmus:
            fmu.doStep(k * STEP, STEP)
    for fmu in fmus:
        fmu.terminate()
        fmu.freeInstance()
    print("lifecycle done", flush=True)


def fatal_free(path: str, name: str, value: str) -> None:
    import gc

    from fmpy.fmi1 import FMICallException

    loaded = Loaded(path)
    fmu = FMU2Slave(guid=loaded.md.guid, unzipDirectory=loaded.dir,
                    modelIdentifier=loaded.md.coSimulation.modelIdentifier,
                    instanceName="refused")
    fmu.instantiate(loggingOn=False)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setReal([loaded.vr[name]], [float(value)])
    try:
        fmu.exitInitializationMode()
    except FMICallException as exc:
        print(f"refused with status {exc.status}", flush=True)
    else:
        raise SystemExit(f"{name} = {value} was not refused")
    fmu.freeInstance()  # after fmi2Fatal: the call a careless host makes
    gc.collect()
    fmu = loaded.new("after")
    for k in range(100):
        fmu.doStep(k * STEP, STEP)
    fmu.terminate()
    fmu.freeInstance()
    gc.collect()
    print("fatal-free done", flush=True)


def modules(out: str, path: str) -> None:
    before = set(sys.modules)
    loaded = Loaded(path)
    before = set(sys.modules)
    fmu = loaded.new("probe")
    fmu.doStep(0.0, STEP)
    added = sorted(set(sys.modules) - before)
    files = {name: getattr(sys.modules[name], "__file__", None) for name in added}
    fmu.terminate()
    fmu.freeInstance()
    still = {name: getattr(sys.modules.get(name), "__file__", None) for name in PREIMPORTED}
    with open(out, "w") as fh:
        json.dump({"added": added, "files": files, "unzipped": os.path.realpath(loaded.dir),
                   "preimported": still}, fh)


#: Names imported by --preimport.
PREIMPORTED: list[str] = []


def preimport(folder: str) -> None:
    sys.path.insert(0, folder)
    for entry in sorted(os.listdir(folder)):
        name = entry[:-3] if entry.endswith(".py") else entry
        if entry.endswith(".py") or os.path.isfile(os.path.join(folder, entry, "__init__.py")):
            __import__(name)
            PREIMPORTED.append(name)


def main(argv: list[str]) -> None:
    if argv[0] == "--preimport":
        preimport(argv[1])
        argv = argv[2:]
    command, args = argv[0], argv[1:]
    if command == "open-loop":
        open_loop(args[0], args[1:])
    elif command == "wheels":
        wheels(args[0], args[1])
    elif command in ("replay-plant", "replay-controller"):
        replay(command.split("-", 1)[1], args[0], args[1], args[2])
    elif command == "lifecycle":
        lifecycle(args)
    elif command == "modules":
        modules(args[0], args[1])
    elif command == "fatal-free":
        fatal_free(args[0], args[1], args[2])
    else:
        raise SystemExit(f"unknown command {command!r}")


if __name__ == "__main__":
    main(sys.argv[1:])
