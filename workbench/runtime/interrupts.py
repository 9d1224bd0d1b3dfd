"""Ctrl-C at safe points: a SIGINT that arrives inside compiled code is held until it returns.

CasADi's Python bindings do not survive a ``KeyboardInterrupt`` raised while a Function is being
evaluated: the call then fails with an unrelated ``SystemError`` or ``NotImplementedError``, and
the best value a search had found is lost. Inside :func:`deferred_interrupt` a SIGINT only sets a
flag; when the block ends the ``KeyboardInterrupt`` is raised in plain Python, where the caller's
``except KeyboardInterrupt`` keeps what was found so far. A second Ctrl-C while deferred
interrupts at once (the user insists).
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from typing import Any

__all__ = ["deferred_interrupt"]


@contextlib.contextmanager
def deferred_interrupt() -> Iterator[None]:
    """Hold SIGINT while the block runs; raise ``KeyboardInterrupt`` after it if one came.

    Outside the main thread, or where SIGINT is ignored, the block runs unchanged.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.getsignal(signal.SIGINT)
    if previous in (signal.SIG_IGN, None):
        yield
        return
    pending: list[int] = []

    def hold(signum: int, frame: Any) -> None:
        if pending:  # a second Ctrl-C: do not wait any longer
            raise KeyboardInterrupt
        pending.append(signum)

    signal.signal(signal.SIGINT, hold)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if pending:
        raise KeyboardInterrupt
