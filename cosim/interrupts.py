"""Ctrl-C and worker processes: the workers never see it, the parent ends them at once.

A terminal sends Ctrl-C (SIGINT) to every process of the foreground group: the command and
its worker processes (a study's process pool, a sweep's Dask workers). A worker that sees
it prints a KeyboardInterrupt traceback, or stops its run half-way and hands back a
partial result. So the workers are started with SIGINT blocked (a blocked signal is
inherited through fork and exec, and Python leaves the mask as it finds it); the parent
alone is interrupted, and it kills the workers it started (:func:`kill`) instead of
waiting for them.

One trap of the standard library: starting its resource tracker blocks SIGINT and SIGTERM
and then *unblocks* them, whatever the mask was before. :func:`ctrl_c_blocked` starts the
tracker first, so that nothing unblocks SIGINT inside the block.
"""

from __future__ import annotations

import os
import signal
import threading
from contextlib import contextmanager
from multiprocessing import resource_tracker

#: How often a wait for a worker-starting thread looks for Ctrl-C [s].
POLL_S = 0.05


@contextmanager
def ctrl_c_blocked():
    """SIGINT blocked in this thread inside the block: the threads and processes started
    in it never see Ctrl-C; one pressed meanwhile reaches this thread when the block ends
    (use it for what takes milliseconds, such as submitting to a process pool)."""
    resource_tracker.ensure_running()
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def call_with_ctrl_c_blocked(function):
    """``function()`` in a thread with SIGINT blocked, so that the threads and processes
    it starts never see Ctrl-C, while this thread waits for it and can be interrupted
    (use it for what takes seconds, such as starting a Dask cluster). Its exception is
    raised here. Interrupted, the thread is left to finish on its own (it is a daemon)."""
    box: dict = {}
    done = threading.Event()

    def target():
        try:
            with ctrl_c_blocked():
                box["value"] = function()
        except BaseException as exc:  # handed to the caller
            box["error"] = exc
        finally:
            done.set()

    threading.Thread(target=target, name="cosim-start-workers", daemon=True).start()
    while not done.wait(POLL_S):
        pass
    if "error" in box:
        raise box["error"]
    return box["value"]


def kill(pids) -> None:
    """End the processes ``pids`` at once (SIGKILL), those already gone ignored."""
    for pid in pids:
        try:
            os.kill(pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
