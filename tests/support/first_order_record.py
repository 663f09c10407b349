"""Reference values of the first-order closed loop, against which
``tests/engine/test_first_order_path.py`` checks that ``integrator = "euler"`` with the
force held over each step (``force_interpolation = "hold"``) still gives what it gave.

The references are readable CSV files in the FMI cross-check style (quoted header, ``time``
first, ``%.16g``), one per run in ``tests/engine/data/first_order/``: the master's scalar
columns every :data:`EVERY` steps, and for the runs marked so the plain loop of the cores
(``<run>.plain.csv``). They are compared with a tolerance (the test says why), not bitwise:
bits depend on the processor (numpy's SIMD reductions and OpenBLAS's kernels sum in other
orders on other CPUs).

History: the first-order path was recorded as SHA-256 digests from commit cb9ea14 (the code
before the second-order scheme), and the current code reproduced them bit for bit on the
machine they were recorded on. The CSV files were then written from commit 29e602c (the last
commit with the digests, whose test passed there), so they hold the same numbers.

Regenerate (only if the first-order path or its inputs are meant to change) from a commit,
with this file of the current tree::

    python tests/support/first_order_record.py --commit 29e602c tests/engine/data/first_order

The script exports that commit with ``git archive``, builds its FMUs with its own code and
runs :data:`RUNS` there (it uses only what every version since cb9ea14 has: ``RunPoint``,
``run_point``, ``run_plain``). Without ``--commit`` it records the working tree.
"""

from __future__ import annotations

import argparse
import csv
import os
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

#: A row of the references every EVERY steps (and the last row always).
EVERY = 20

def recorded_columns(signals) -> list[str]:
    """The master's columns that are recorded: every scalar signal (the 64 weights enter
    through W_norm and through the force they produce)."""
    return [c for c in signals if not c.startswith("W_hat[")]


#: The plain loop's columns that every version has.
PLAIN_COLUMNS = ("time", "body_displacement", "body_acceleration", "tire_force",
                 "actuator_force", "actuator_force_delayed")


def sample_rows(n: int) -> np.ndarray:
    """Indices of the rows kept of a run of ``n`` rows: every EVERY-th and the last."""
    return np.unique(np.r_[np.arange(0, n, EVERY), n - 1])


def record(fmus: dict, extra_parameters: dict | None = None, extra_options: dict | None = None,
           names=None) -> dict:
    """``{run: {"master": {column: array}, "plain": {column: array}}}`` of RUNS (or of the
    runs ``names``), full length; :func:`write` keeps the sampled rows."""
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
        entry = {"master": {"time": np.asarray(result.time, dtype=float)}}
        for column in recorded_columns(result.signals):
            entry["master"][column] = np.asarray(result.signals[column], dtype=float)
        if plain:
            values = {"tau_nominal": point.delay, "law": "ft", **parameters}
            if point.controller != "ft":
                values.update({"emod": {"law": "emod"}, "sigma": {"law": "sigma"}}
                              [point.controller])
            run_options = {"force_interpolation": extra_options["force_interpolation"]} \
                if extra_options else {}
            columns = run_plain(point.experiment(), ControllerParameters(**values), **run_options)
            entry["plain"] = {c: np.asarray(columns[c], dtype=float) for c in PLAIN_COLUMNS}
        out[name] = entry
    return out


def write_csv(path: Path, columns: dict) -> None:
    """FMI cross-check style: quoted header, ``time`` first, ``%.16g`` (round-trips)."""
    names = list(columns)
    rows = sample_rows(len(columns["time"]))
    with open(path, "w", newline="") as f:
        writer = csv.writer(f, quoting=csv.QUOTE_NONE, lineterminator="\n")
        f.write(",".join(f'"{n}"' for n in names) + "\n")
        for i in rows:
            writer.writerow([f"{columns[n][i]:.16g}" for n in names])


def read_csv(path: Path) -> dict[str, np.ndarray]:
    """``{column: values}`` of a reference file (``nan`` where a run had NaN)."""
    with open(path, newline="") as f:
        reader = csv.reader(f)
        names = next(reader)
        data = np.array([[float(v) for v in row] for row in reader], dtype=float)
    return {n: data[:, i] for i, n in enumerate(names)}


def write(runs: dict, folder: Path) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    for name, entry in runs.items():
        write_csv(folder / f"{name}.csv", entry["master"])
        if "plain" in entry:
            write_csv(folder / f"{name}.plain.csv", entry["plain"])


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path, help="folder of the reference CSV files")
    parser.add_argument("--commit", help="record this commit (git archive) instead of the tree")
    args = parser.parse_args(argv)
    out = args.out.resolve()
    if args.commit:
        repo = Path(__file__).resolve().parents[2]
        with tempfile.TemporaryDirectory() as tmp:
            archive = subprocess.run(["git", "-C", str(repo), "archive", args.commit],
                                     check=True, capture_output=True).stdout
            subprocess.run(["tar", "-x", "-C", tmp], input=archive, check=True)
            env = {**os.environ, "PYTHONPATH": tmp, "OPENBLAS_NUM_THREADS": "1"}
            subprocess.run([sys.executable, __file__, str(out)], cwd=tmp, env=env, check=True)
        return
    from cosim.build.fmus import build_all

    with tempfile.TemporaryDirectory() as tmp:
        fmus = {k: str(v) for k, v in build_all(Path(tmp)).items()}
        write(record(fmus, NEW_SETTINGS["controller"], NEW_SETTINGS["run"]), out)


if __name__ == "__main__":
    main()
