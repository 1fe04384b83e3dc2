"""The signals that stop a run or a driver: SIGINT, SIGTERM and SIGHUP (:data:`STOP_SIGNALS`;
a single run handles them in :func:`sheetfold.simulation.stop_on_signals`).

SIGTERM and SIGHUP stop a driver of many cases (``sheetfold sweep``, ``sheetfold
reproduce``) as Ctrl-C does: running cases save a checkpoint, finished ones are kept, and
the exit status says which signal it was (128 + its number).

Only the first signal interrupts: a second one (a scheduler repeating its SIGTERM) must not
break off the bounded wait in which the cases save their state.  The interrupt is raised as
KeyboardInterrupt, the drivers' existing way to stop; if it lands inside a finaliser or
weakref callback, where Python only reports it ("Exception ignored ...") and the interrupt
would be lost, the signal is delivered again once that callback has returned.
"""

from __future__ import annotations

import contextlib
import signal
import sys
from typing import Iterator

STOP_SIGNALS = tuple(getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP")
                     if hasattr(signal, name))


@contextlib.contextmanager
def interrupts() -> Iterator[list[int]]:
    """While active, the stop signals raise KeyboardInterrupt (once); yields the list of the
    signals received (the first is the one that stopped the driver)."""
    received: list[int] = []
    lost: list[bool] = []

    def on_signal(signum, frame):
        if received and not lost:
            return
        lost.clear()
        received.append(signum)
        raise KeyboardInterrupt

    default_hook = sys.unraisablehook

    def on_unraisable(unraisable):
        if isinstance(unraisable.exc_value, KeyboardInterrupt) and received:
            lost.append(True)
            signal.raise_signal(received[-1])
            return
        default_hook(unraisable)

    old = {s: signal.signal(s, on_signal) for s in STOP_SIGNALS}
    sys.unraisablehook = on_unraisable
    try:
        yield received
    finally:
        sys.unraisablehook = default_hook
        for s, handler in old.items():
            signal.signal(s, handler)


def exit_status(received: list[int]) -> int:
    """128 + the signal that stopped the driver (SIGINT if none was recorded)."""
    return 128 + int(received[0] if received else signal.SIGINT)
