"""Ctrl-C (issue 20, section 3, items 2-4): every command stops soon, keeps what it
computed, says so, exits with 130 and prints no traceback, from its workers neither.

Each command is started in a session of its own and sent SIGINT to its whole process group,
as a terminal sends Ctrl-C, once it has started real work (a file, a line on stderr, its
worker processes).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import psutil
import pytest

pytestmark = pytest.mark.integration

#: Seconds a command may take to stop after Ctrl-C: 2 s (the requirement) on a machine that
#: is not overloaded. The tests share machines (here four sessions on two cores), where
#: every wall time stretches with the load, so the limit grows with the load per core.
STOP_LIMIT_S = 2.0
#: Seconds to wait for a command to reach its real work.
START_TIMEOUT_S = 180.0


def stop_limit() -> float:
    return STOP_LIMIT_S * max(1.0, os.getloadavg()[0] / (os.cpu_count() or 1))


@pytest.fixture(scope="module")
def fmu_dir(fmus):
    return str(Path(fmus["QuarterCarPlant"]).parent)


class Command:
    """A ``cosim`` command in its own session, its stderr read as it comes."""

    def __init__(self, args, cwd):
        # Its own temporary folder: the Dask workers' scratch space, where they cache the
        # FMUs when they are ready to run (:func:`_dask_ready`).
        self.tmp = Path(cwd) / "tmp"
        self.tmp.mkdir()
        self.proc = subprocess.Popen([sys.executable, "-m", "cosim", *args], cwd=cwd,
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     text=True, start_new_session=True,
                                     env={**os.environ, "TMPDIR": str(self.tmp)})
        self.err: list[str] = []
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()

    def _read(self):
        for line in iter(self.proc.stderr.readline, ""):
            self.err.append(line)

    def wait_for(self, ready, what: str):
        deadline = time.monotonic() + START_TIMEOUT_S
        while not ready():
            assert self.proc.poll() is None, f"ended before {what}: {''.join(self.err)}"
            assert time.monotonic() < deadline, f"no {what} after {START_TIMEOUT_S} s"
            time.sleep(0.05)

    def workers(self) -> list[psutil.Process]:
        return psutil.Process(self.proc.pid).children(recursive=True)

    def interrupt(self) -> tuple[float, str, str, list]:
        """Ctrl-C to the group; ``(seconds to exit, stdout, stderr, its child processes)``."""
        pids = self.workers()
        sent = time.monotonic()
        os.killpg(self.proc.pid, signal.SIGINT)
        out = self.proc.stdout.read()
        self.proc.wait(timeout=60)
        took = time.monotonic() - sent
        self.reader.join(10)
        return took, out, "".join(self.err), pids


def _check_stopped(cmd: Command, took: float, err: str, children: list) -> None:
    assert cmd.proc.returncode == 130, err
    assert took < stop_limit(), f"{took:.2f} s to stop"
    assert "Traceback" not in err and "\r" not in err, err
    # The workers are gone too (killed; the resource tracker leaves once its parent has).
    _, alive = psutil.wait_procs(children, timeout=stop_limit())
    assert not [p for p in alive if p.status() != psutil.STATUS_ZOMBIE], \
        [" ".join(p.cmdline()) for p in alive]


def _dask_ready(cmd: Command, n: int):
    """Whether ``n`` Dask workers hold the FMUs: the runs are submitted next."""
    return lambda: len(list(cmd.tmp.glob("dask-scratch-space/*/cosim-fmus/*/"
                                         "QuarterCarPlant.fmu"))) >= n


def _has_workers(cmd: Command, n: int):
    """Whether ``n`` worker processes run (spawned by multiprocessing, for a process pool or
    the Dask nannies; its resource tracker is not one)."""
    def ready():
        try:
            return sum("spawn_main" in " ".join(p.cmdline()) for p in cmd.workers()) >= n
        except psutil.Error:  # a process that ended meanwhile
            return False
    return ready


def test_ctrl_c_while_cosim_starts_is_one_line(tmp_path):
    cmd = Command(["run", "--out", "o"], tmp_path)
    time.sleep(0.3)  # in the imports
    took, _, err, _ = cmd.interrupt()
    _check_stopped(cmd, took, err, [])
    assert err.strip() in ("cosim: interrupted", "cosim run: interrupted")


def test_an_interrupted_run_keeps_its_rows_and_marks_its_figure(tmp_path, fmu_dir):
    cmd = Command(["run", "--road", "iso8608-C", "--speed", "20", "--stop-time", "120",
                   "--out", "o", "--fmu-dir", fmu_dir], tmp_path)
    result = tmp_path / "o" / "result.csv"
    cmd.wait_for(lambda: result.is_file() and result.stat().st_size > 200_000, "rows")
    took, out, err, pids = cmd.interrupt()
    _check_stopped(cmd, took, err, pids)
    metrics = json.loads((tmp_path / "o" / "metrics.json").read_text())
    assert metrics["success"] is False and metrics["message"].startswith("interrupted at t =")
    assert 0 < metrics["end_time"] < 120
    assert (tmp_path / "o" / "run.png").is_file()
    assert "interrupted at t =" in out


def test_an_interrupted_sweep_writes_the_runs_done_and_says_how_many(tmp_path, fmu_dir):
    cmd = Command(["sweep", "--grid", "delay=0.01,0.02,0.03,0.04,0.05,0.06", "--set",
                   "road=iso8608-C", "--set", "stop_time=30", "--workers", "2", "--out", "s",
                   "--fmu-dir", fmu_dir], tmp_path)
    cmd.wait_for(_dask_ready(cmd, 2), "Dask workers with the FMUs")
    time.sleep(2.0)  # the runs going
    took, out, err, pids = cmd.interrupt()
    _check_stopped(cmd, took, err, pids)
    info = json.loads((tmp_path / "s" / "sweep.json").read_text())
    assert info["interrupted"] is True and info["not_run"] > 0
    assert (tmp_path / "s" / "runs.csv").is_file() and (tmp_path / "s" / "sweep.png").is_file()
    assert f"{6 - info['not_run']} of 6 runs" in out


def test_an_interrupted_tuning_draws_no_verdict(tmp_path, fmu_dir):
    cmd = Command(["tune", "--trials", "40", "--batch", "4", "--stop-time", "3", "--workers",
                   "2", "--out", "t", "--fmu-dir", fmu_dir], tmp_path)
    cmd.wait_for(_dask_ready(cmd, 2), "Dask workers with the FMUs")
    time.sleep(2.0)
    took, _, err, pids = cmd.interrupt()
    _check_stopped(cmd, took, err, pids)
    info = json.loads((tmp_path / "t" / "tune.json").read_text())
    assert info["interrupted"] is True and info["trials_done"] < 40
    report = (tmp_path / "t" / "report.md").read_text()
    assert f"**Interrupted** (Ctrl-C) after {info['trials_done']} of 40 trials" in report
    assert "**No.**" not in report and "**Yes.**" not in report


@pytest.mark.parametrize("workers", ["1", "2"])
def test_an_interrupted_comfort_study_stops_and_keeps_its_runs(tmp_path, fmu_dir, workers):
    cmd = Command(["-v", "comfort", "--classes", "C", "--speeds", "20", "--seeds", "0,1,2",
                   "--stop-time", "20", "--workers", workers, "--out", "c", "--fmu-dir",
                   fmu_dir], tmp_path)
    if workers == "1":  # the runs are in this process: a second one has started
        cmd.wait_for(lambda: "".join(cmd.err).count("running ") >= 2, "the second run")
    else:
        cmd.wait_for(_has_workers(cmd, 2), "worker processes")
        time.sleep(3.0)
    took, _, err, pids = cmd.interrupt()
    _check_stopped(cmd, took, err, pids)
    assert "cosim comfort: interrupted after" in err
    rows = (tmp_path / "c" / "runs.csv").read_text().splitlines()
    assert rows[0].startswith("run,controller") and len(rows) - 1 < 18
    assert not (tmp_path / "c" / "report.md").exists()


def test_an_interrupted_frequency_response_writes_the_frequencies_measured(tmp_path, fmu_dir):
    cmd = Command(["-v", "frequency-response", "--controller", "ft", "--points", "12",
                   "--workers", "1", "--out", "f", "--fmu-dir", fmu_dir], tmp_path)
    cmd.wait_for(lambda: "".join(cmd.err).count("running ") >= 2, "the second frequency")
    took, out, err, pids = cmd.interrupt()
    _check_stopped(cmd, took, err, pids)
    info = json.loads((tmp_path / "f" / "frequency_response.json").read_text())
    assert info["interrupted"] is True
    measured = info["controllers"]["ft"]["frequency"]
    assert 1 <= len(measured) < 12
    rows = (tmp_path / "f" / "frequency_response.csv").read_text().splitlines()
    assert len(rows) - 1 == len(measured)
    assert (tmp_path / "f" / "frequency_response.png").is_file()
    assert out.startswith(f"INTERRUPTED: {len(measured)} of 12 runs measured")


def test_an_interrupted_frequency_response_on_processes_stops(tmp_path, fmu_dir):
    cmd = Command(["frequency-response", "--controller", "ft", "--points", "12", "--workers",
                   "2", "--out", "f", "--fmu-dir", fmu_dir], tmp_path)
    cmd.wait_for(_has_workers(cmd, 2), "worker processes")
    time.sleep(3.0)
    took, _, err, pids = cmd.interrupt()
    _check_stopped(cmd, took, err, pids)
