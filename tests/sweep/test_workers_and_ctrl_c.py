"""cosim.interrupts: worker processes start with SIGINT blocked; Ctrl-C ends a batch with
what was done."""

from __future__ import annotations

import signal
import subprocess
import sys

import pytest

from cosim.interrupts import Interrupted, call_with_ctrl_c_blocked, ctrl_c_blocked, map_in_processes

#: A child that prints the signals blocked in it.
SHOW_MASK = [sys.executable, "-c",
             ("import signal; print(sorted(int(s) for s in "
              "signal.pthread_sigmask(signal.SIG_BLOCK, [])))")]


def _blocked_in_child() -> list[int]:
    return eval(subprocess.run(SHOW_MASK, capture_output=True, text=True, check=True).stdout)


def test_a_process_started_with_ctrl_c_blocked_never_sees_it():
    before = signal.pthread_sigmask(signal.SIG_BLOCK, [])
    assert int(signal.SIGINT) not in _blocked_in_child()
    with ctrl_c_blocked():
        assert int(signal.SIGINT) in _blocked_in_child()
    assert signal.pthread_sigmask(signal.SIG_BLOCK, []) == before


def test_a_thread_with_ctrl_c_blocked_hands_back_its_value_and_its_error():
    assert call_with_ctrl_c_blocked(lambda: int(signal.SIGINT) in _blocked_in_child())

    def fails():
        raise ValueError("no cluster")

    with pytest.raises(ValueError, match="no cluster"):
        call_with_ctrl_c_blocked(fails)


def _square(x):
    return x * x


def test_map_in_processes_keeps_the_task_order():
    assert map_in_processes(_square, [3, 1, 2], workers=2) == [9, 1, 4]
    assert map_in_processes(_square, [3, 1, 2], workers=1) == [9, 1, 4]


def test_a_run_stopped_by_ctrl_c_in_this_process_ends_the_batch_with_what_was_done():
    seen = []

    def run(task):  # the third run is the one Ctrl-C stopped half-way
        seen.append(task)
        return {"message": "interrupted at t = 0.5 s" if task == 3 else "completed",
                "task": task}

    with pytest.raises(Interrupted) as info:
        map_in_processes(run, [1, 2, 3, 4, 5], was_interrupted=lambda r:
                         r["message"].startswith("interrupted"))
    assert seen == [1, 2, 3]  # the batch did not go on
    assert [r and r["task"] for r in info.value.done] == [1, 2, None, None, None]
    assert isinstance(info.value, KeyboardInterrupt)  # uncaught, it is a Ctrl-C
