"""Stopping a training run cleanly on SIGINT (Ctrl-C) or SIGTERM (`timeout`, a batch system).

The first signal only sets `StopRequests.requested`; the training loop sees it at the next
episode boundary, checkpoints and returns (`rlbench train` exits with 130), so nothing of the
finished episodes is lost and `--resume` continues from exactly there. A second signal raises
KeyboardInterrupt at once (the run then keeps its last scheduled checkpoint). A flag set by a
handler cannot be swallowed the way a KeyboardInterrupt raised inside a weakref callback or a
`__del__` is (Python prints "Exception ignored" and carries on).
"""
from __future__ import annotations

import signal
import sys
import threading

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class StopRequests:
    """A context manager that installs the handlers (main thread only; elsewhere it does nothing)."""

    def __init__(self, enabled: bool = True):
        self.enabled = enabled and threading.current_thread() is threading.main_thread()
        self.requested = False
        self._previous: dict[int, object] = {}

    def __enter__(self) -> "StopRequests":
        if self.enabled:
            for number in SIGNALS:
                self._previous[number] = signal.signal(number, self._handle)
        return self

    def __exit__(self, *exc) -> None:
        self._restore()

    def _restore(self) -> None:
        for number, handler in self._previous.items():
            signal.signal(number, handler)
        self._previous = {}

    def _handle(self, number: int, frame) -> None:
        if self.requested:
            self._restore()
            raise KeyboardInterrupt
        self.requested = True
        print(f"\n{signal.Signals(number).name}: stopping after this episode (checkpoint kept; again to stop "
              "at once)", file=sys.stderr, flush=True)
