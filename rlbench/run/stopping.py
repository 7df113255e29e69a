"""One way to stop a run or a sweep: SIGINT (Ctrl-C) or SIGTERM (`timeout`, a batch system).

The first signal only sets a flag (`requested()`). A run looks at it at every point where it
can stop without losing finished work: after each training episode (it checkpoints there and
returns status "interrupted"), and between prepare chunks (the controller's progress callback),
evaluation episodes and the steps of the final phase, where `check()` raises `Stopped` (the
last checkpoint is kept as it is; `--resume` redoes what followed it). `rlbench train` then
exits 130. A second signal raises KeyboardInterrupt at once. A flag set by a handler cannot be
swallowed the way a KeyboardInterrupt raised inside a weakref callback or a `__del__` is
(Python prints "Exception ignored" and carries on).

`handled()` installs the handlers for one command (main thread only) and restores the previous
ones after it. A sweep's pool workers ignore SIGINT (the terminal sends Ctrl-C to the whole
process group) and stop on the SIGTERM the sweep forwards to them (`worker_handles`; a repeated
one changes nothing, the sweep's second signal kills them); they also get SIGTERM when the sweep
process dies, and then exit once their job is left in order (`worker_job`), so none is left
behind waiting on the pool's queue.
"""
from __future__ import annotations

import os
import signal
import sys
import threading
from contextlib import contextmanager

SIGNALS = (signal.SIGINT, signal.SIGTERM)
_flag = {"requested": False}
_worker = {"sweep_pid": None, "in_job": False}   # a sweep's pool worker: its sweep process, whether a job runs


class Stopped(BaseException):
    """A stop was requested; raised where the run can stop (`check`). A BaseException, like
    KeyboardInterrupt, so that no `except Exception` in a controller's prepare swallows it."""


def requested() -> bool:
    """Whether a stop was requested since the handlers were installed."""
    return _flag["requested"]


def check() -> None:
    """Raise `Stopped` when a stop was requested."""
    if _flag["requested"]:
        raise Stopped("stop requested")


def _handle(number: int, frame) -> None:
    if _flag["requested"]:
        raise KeyboardInterrupt
    _request(number, "again to stop at once")


def _request(number: int, then: str) -> None:
    _flag["requested"] = True
    print(f"\n{signal.Signals(number).name}: stopping at the next episode boundary (the last checkpoint is kept; "
          f"{then})", file=sys.stderr, flush=True)


@contextmanager
def handled():
    """SIGINT and SIGTERM request a stop while the block runs (in the main thread; elsewhere
    the block runs as it is); the previous handlers come back after it."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {number: signal.signal(number, _handle) for number in SIGNALS}
    _flag["requested"] = False
    try:
        yield
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler)
        _flag["requested"] = False


def worker_handles() -> None:
    """In a sweep's pool worker, for its whole life: SIGTERM requests a stop, SIGINT is ignored
    (the sweep forwards its own stop), and the death of the sweep process sends SIGTERM (Linux).
    A repeated SIGTERM never abandons the run: the parent-death signal comes once for every
    thread of the sweep process as it dies, and the sweep stops its workers at once with SIGKILL."""
    import multiprocessing

    parent = multiprocessing.parent_process()
    _worker["sweep_pid"] = None if parent is None else parent.pid
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _handle_in_worker)
    if sys.platform.startswith("linux"):
        import ctypes

        ctypes.CDLL(None).prctl(1, signal.SIGTERM)   # PR_SET_PDEATHSIG
    if _sweep_gone():   # the sweep died while this worker started
        raise SystemExit("the sweep process is gone")


def _sweep_gone() -> bool:
    """Whether this is a sweep's pool worker whose sweep process has died (it was reparented)."""
    return _worker["sweep_pid"] is not None and os.getppid() != _worker["sweep_pid"]


def _exit_if_sweep_gone() -> None:
    if _sweep_gone():
        os._exit(128 + signal.SIGTERM)   # no job under way: nothing to keep, and nobody reads a result


def _handle_in_worker(number: int, frame) -> None:
    if not _worker["in_job"]:
        _exit_if_sweep_gone()   # between jobs, waiting on the pool's queue, which no one will fill
    if not _flag["requested"]:
        _request(number, "the sweep's second signal kills the workers")


@contextmanager
def worker_job():
    """Around one job in a sweep's pool worker: once the sweep process has died, the worker
    exits before the job starts and as soon as it has ended (its run stopped at an episode
    boundary), instead of going back to a queue no one fills."""
    _exit_if_sweep_gone()
    _worker["in_job"] = True
    try:
        yield
    finally:
        _worker["in_job"] = False
        _exit_if_sweep_gone()
