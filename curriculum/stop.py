"""SIGTERM or Ctrl-C ends a run at its next control step (PPO's: at its rollout's end) with a
checkpoint, so nothing is lost:
a cluster's time limit, a sitting's end or an impatient user all leave a run that `resume=`
(or the same multirun command) continues exactly. A second Ctrl-C stops at once."""
from __future__ import annotations

import os
import signal
import threading

SIGNALS = (signal.SIGTERM, signal.SIGINT)


class Stopped(BaseException):
    """Raised by the training loop once a stop was asked for and the checkpoint is written;
    a BaseException, so no per-job error handler mistakes it for a failed run."""


class StopSignals:
    """While active, SIGTERM and SIGINT are noted (signum) instead of killing the process;
    deliver() then puts the old handlers back and sends the signal again, so the process ends
    as that signal would have ended it (its exit status says which)."""

    def __init__(self):
        self.signum = None
        self.previous = {}

    def __enter__(self) -> "StopSignals":
        if threading.current_thread() is threading.main_thread():  # signals reach only that one
            for s in SIGNALS:
                self.previous[s] = signal.signal(s, self._note)
        return self

    def _note(self, signum, frame) -> None:
        if signum == signal.SIGINT and self.signum == signal.SIGINT:
            self.restore()  # Ctrl-C twice: the usual KeyboardInterrupt, now
            raise KeyboardInterrupt
        if self.signum is None:  # a SIGTERM while already stopping (a launcher's) changes nothing
            self.signum = signum

    @property
    def name(self) -> str:
        return signal.Signals(self.signum).name

    def restore(self) -> None:
        for s, handler in self.previous.items():
            signal.signal(s, handler)
        self.previous = {}

    def __exit__(self, *exc) -> None:
        self.restore()

    def deliver(self) -> None:
        self.restore()
        os.kill(os.getpid(), self.signum)
