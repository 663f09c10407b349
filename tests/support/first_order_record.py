"""Fingerprints of the first-order closed loop, recorded from the code before the
second-order scheme existed (commit cb9ea14), against which
``tests/engine/test_first_order_path.py`` checks that ``integrator = "euler"`` with the
force held over each step (``force_interpolation = "hold"``) still gives bitwise the same
results.

Regenerate (only if the first-order path or its inputs are meant to change) from a
checkout of that commit with the current tree's road synthesis (the road is an input of
the loop, not part of its scheme: the block synthesis of ISO 8608 roads, which came later,
changes the rough-lane road by rounding and with it the recorded runs on it; the runs on
the bump were recorded again with it and came out the same), with this file of the current
tree::

    git archive cb9ea14 | tar -x -C /tmp/first-order
    cp <repo>/cosim/roads/iso8608.py /tmp/first-order/cosim/roads/
    cd /tmp/first-order && OPENBLAS_NUM_THREADS=1 PYTHONPATH=/tmp/first-order \\
        python <repo>/tests/support/first_order_record.py <repo>/tests/engine/data/first_order.json

The script uses only what both versions have (``RunPoint``, ``run_point``,
``run_plain``); the test passes the new settings on top (:data:`NEW_SETTINGS`).
"""

from __future__ import annotations

import hashlib
import json
import platform
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

#: name -> (RunPoint settings, with the plain loop too). 1 s at h = 1 ms unless said.
RUNS = {
    "bump-ft-40ms": (dict(road="bump", controller="ft", delay=0.04, stop_time=1.0), True),
    "rough-emod-12.3ms": (dict(road="rough-lane", controller="emod", delay=0.0123, stop_time=1.0,
                               parameters=(("Gamma", 80.0), ("L", 0.06))), True),
    "rough-ft-pe-setup": (dict(road="rough-lane", controller="ft", delay=0.04, stop_time=1.0,
                               parameters=(("Gamma", 80.0), ("L", 0.06), ("fls_centres", "-1,1"),
                                           ("fls_width", 1.0),
                                           ("fls_input_scaling", "500,25,1"))), False),
    "bump-ft-saturated": (dict(road="bump", controller="ft", delay=0.04, stop_time=1.0,
                               parameters=(("U_max", 800.0),)), False),
    "bump-sigma-2ms": (dict(road="bump", controller="sigma", delay=0.04, stop_time=1.0,
                            step=0.002), True),
    "rough-nocomp-40ms": (dict(road="rough-lane", controller="nocomp", delay=0.04,
                               stop_time=1.0), False),
}

#: What the current code needs on top of RUNS for the first-order path.
NEW_SETTINGS = {"controller": {"integrator": "euler"}, "run": {"force_interpolation": "hold"}}

#: Where the recorded runs' road synthesis came from (the docstring's regeneration).
ROAD_SYNTHESIS = "the current cosim/roads/iso8608.py (block synthesis, after cb9ea14)"

#: Columns whose last value is recorded as a number too.
LAST_VALUES = ("body_displacement", "body_acceleration", "actuator_force", "W_norm")

#: The plain loop's columns that both versions have.
PLAIN_COLUMNS = ("time", "body_displacement", "body_acceleration", "tire_force",
                 "actuator_force", "actuator_force_delayed")


def platform_tag() -> dict:
    """Where bitwise results are comparable: the same numpy (and its BLAS), CPU and Python."""
    return {"numpy": np.__version__, "machine": platform.machine(),
            "python": platform.python_version()}


def fingerprint(values) -> str:
    """SHA-256 of the little-endian float64 bytes of ``values``."""
    return hashlib.sha256(np.ascontiguousarray(values, dtype="<f8").tobytes()).hexdigest()


def record(fmus: dict, extra_parameters: dict | None = None, extra_options: dict | None = None,
           names=None) -> dict:
    """``{run: {"master": {column: sha256}, "plain": {...}, "last": {...}}}`` of RUNS (or
    of the runs ``names``)."""
    from cosim.engine.plain_loop import run_plain
    from cosim.engine.point import RunPoint, run_point
    from fmu_controller.parameters import ControllerParameters

    out = {}
    for name, (settings, plain) in RUNS.items():
        if names is not None and name not in names:
            continue
        settings = dict(settings)
        parameters = dict(settings.pop("parameters", ()))
        parameters.update(extra_parameters or {})
        point = RunPoint(**settings, parameters=tuple(parameters.items()))
        result = run_point(point, fmus, **(extra_options or {}))
        entry = {"master": {"time": fingerprint(result.time)},
                 "last": {"time": float(result.time[-1])}}
        for column, values in result.signals.items():
            entry["master"][column] = fingerprint(values)
            if column in LAST_VALUES:  # to see what changed, should a fingerprint differ
                entry["last"][column] = float(values[-1]) if np.isfinite(values[-1]) else None
        if plain:
            values = {"tau_nominal": point.delay, "law": "ft", **parameters}
            if point.controller != "ft":
                values.update({"emod": {"law": "emod"}, "sigma": {"law": "sigma"}}
                              [point.controller])
            run_options = {"force_interpolation": extra_options["force_interpolation"]} \
                if extra_options else {}
            columns = run_plain(point.experiment(), ControllerParameters(**values), **run_options)
            entry["plain"] = {c: fingerprint(columns[c]) for c in PLAIN_COLUMNS}
        out[name] = entry
    return out


def main(path: str) -> None:
    from cosim.build.fmus import build_all

    with tempfile.TemporaryDirectory() as tmp:
        fmus = {k: str(v) for k, v in build_all(Path(tmp)).items()}
        runs = record(fmus)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip() or "cb9ea14"
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text(json.dumps({"recorded_from": commit,
                                      "road_synthesis_from": ROAD_SYNTHESIS,
                                      "platform": platform_tag(), "runs": runs},
                                     indent=1) + "\n")


if __name__ == "__main__":
    main(sys.argv[1])
