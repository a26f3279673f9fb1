"""Stopping a long run cleanly: SIGINT / SIGTERM end the time loop (and a study's queue) at
the next step boundary instead of inside an FMU call.

The CLI installs the handlers for the command's duration (:meth:`StopRequest.handling_signals`);
the first signal only records the request, so the FMUs finish their step, the results computed
so far are written with ``status = "failed: interrupted at t = … s"`` and both FMUs are freed;
a second signal ends at once (``KeyboardInterrupt``). Without installed handlers nothing changes.
"""
from __future__ import annotations

import contextlib
import signal

from master.errors import TtbiError


class Interrupted(TtbiError):
    """The run was asked to stop (SIGINT / SIGTERM) and stopped at a step boundary."""

    def __init__(self, time: float | None = None, what: str = "interrupted"):
        self.time = time
        super().__init__(what if time is None else f"{what} at t = {time:.6g} s")


class StopRequest:
    """A stop asked for by a signal: ``reason`` is None until then."""

    def __init__(self):
        self.reason: str | None = None

    def request(self, reason: str = "interrupted") -> None:
        self.reason = reason

    def clear(self) -> None:
        self.reason = None

    def check(self, time: float | None = None) -> None:
        """Raise :class:`Interrupted` if a stop was requested."""
        if self.reason is not None:
            raise Interrupted(time, self.reason)

    def _handler(self, signum, frame) -> None:
        if self.reason is not None:            # the second signal: end at once
            raise KeyboardInterrupt
        name = signal.Signals(signum).name
        self.request(f"interrupted ({name})")

    @contextlib.contextmanager
    def handling_signals(self):
        """SIGINT and SIGTERM request a stop while the block runs (main thread only)."""
        self.clear()
        old = {s: signal.signal(s, self._handler) for s in (signal.SIGINT, signal.SIGTERM)}
        try:
            yield self
        finally:
            for s, h in old.items():
                signal.signal(s, h)


STOP = StopRequest()
