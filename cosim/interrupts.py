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

import concurrent.futures
import multiprocessing
import os
import signal
import threading
from contextlib import contextmanager
from multiprocessing import resource_tracker

#: How often a wait looks for Ctrl-C [s]. A signal that the kernel hands to another thread
#: than the main one is only seen when the main thread runs: a wait without a timeout would
#: see it when the next result comes, seconds later.
POLL_S = 0.05


class Interrupted(KeyboardInterrupt):
    """Ctrl-C stopped a batch of work; ``done`` holds what was computed (for
    :func:`map_in_processes` a list in task order, None for a task not done)."""

    def __init__(self, done):
        super().__init__("interrupted")
        self.done = done


@contextmanager
def ctrl_c_blocked(processes: bool = True):
    """SIGINT blocked in this thread inside the block: the threads and processes started
    in it never see Ctrl-C; one pressed meanwhile reaches this thread when the block ends
    (use it for what takes milliseconds, such as submitting to a process pool). Without
    ``processes`` (only threads are started) the resource tracker is not started first."""
    if processes:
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
        except BaseException as exc:  # noqa: BLE001  (handed to the caller, raised there)
            box["error"] = exc
        finally:
            done.set()

    threading.Thread(target=target, name="cosim-start-workers", daemon=True).start()
    while not done.wait(POLL_S):
        pass
    if "error" in box:
        raise box["error"]
    return box["value"]


def start_thread(target, name: str) -> threading.Thread:
    """A daemon thread running ``target`` that never receives Ctrl-C (so that the kernel
    hands it to the main thread)."""
    thread = threading.Thread(target=target, name=name, daemon=True)
    with ctrl_c_blocked(processes=False):
        thread.start()
    return thread


def kill(pids) -> None:
    """End the processes ``pids`` at once (SIGKILL), those already gone ignored."""
    for pid in pids:
        try:
            os.kill(pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass


def map_in_processes(function, tasks: list, workers: int = 1, *, on_done=None,
                     was_interrupted=None) -> list:
    """``function(task)`` for every task, in ``workers`` spawned processes (in this one for
    1); the results in task order.

    ``on_done(result)`` is called as each result comes back (a progress bar). The worker
    processes never see Ctrl-C; on Ctrl-C they are killed (not waited for) and
    :class:`Interrupted` is raised with the results so far. In this process a run that
    caught Ctrl-C itself (the master stops a run between two steps) returns a partial
    result: ``was_interrupted(result)`` tells, and it is dropped and the batch stops the
    same way.
    """
    results: list = [None] * len(tasks)
    if workers == 1:
        for i, task in enumerate(tasks):
            try:
                result = function(task)
            except KeyboardInterrupt:  # outside a run's steps (loading the FMUs ...)
                raise Interrupted(results) from None
            if was_interrupted is not None and was_interrupted(result):
                raise Interrupted(results)
            results[i] = result
            if on_done is not None:
                on_done(result)
        return results
    ctx = multiprocessing.get_context("spawn")  # pythonfmu FMUs: one interpreter each
    pool = concurrent.futures.ProcessPoolExecutor(workers, mp_context=ctx)
    try:
        with ctrl_c_blocked():  # the pool starts its processes as tasks are submitted
            futures = {pool.submit(function, task): i for i, task in enumerate(tasks)}
        pending = set(futures)
        while pending:
            done, pending = concurrent.futures.wait(
                pending, timeout=POLL_S, return_when=concurrent.futures.FIRST_COMPLETED)
            for future in done:
                results[futures[future]] = result = future.result()
                if on_done is not None:
                    on_done(result)
    except KeyboardInterrupt:
        # The pool's own processes (a private attribute: the executor has no way to
        # kill them; shutdown would wait for every run already started).
        kill(list(getattr(pool, "_processes", None) or {}))
        # With its processes gone the pool shuts down at once; waiting for it frees its
        # queues' semaphores (else the resource tracker warns of leaked ones at exit).
        pool.shutdown(wait=True, cancel_futures=True)
        raise Interrupted(results) from None
    pool.shutdown(wait=True)
    return results
