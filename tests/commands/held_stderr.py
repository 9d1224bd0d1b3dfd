"""Run ``python -m workbench ARGS`` and hold it for a while after it prints a stderr line that
matches PATTERN, so that a signal sent on that line always finds it still at work.

Usage: ``python held_stderr.py PATTERN ARGS...``. Used by the interrupt tests: without the
hold, a warm cache can finish the remaining work between the line and the signal, and the
test would race the command. The hold is a sleep inside the progress write, i.e. inside the
work itself, so an interrupt there takes the command's own path (exit 130, no output). It
ends as soon as the signal has come, so the test waits for the command, not for the hold.
"""

from __future__ import annotations

import re
import runpy
import signal
import sys
import time
from typing import Any

HOLD_S = 20.0  # the signal arrives within milliseconds; this only has to outlast it


def _hold() -> None:
    """Sleep until a SIGINT has come (at most HOLD_S), then go on with the command's own handler.

    The command's handler runs as it would have: a handler that raises ``KeyboardInterrupt``
    ends the hold there; one that only notes the signal (a deferred interrupt, inside compiled
    work) returns, and the hold ends then instead of sleeping out HOLD_S, so the command goes on
    to its own interruption path at once.
    """
    handler = signal.getsignal(signal.SIGINT)
    if not callable(handler):  # ignored or default: nothing to wrap, the plain hold
        _sleep_until(time.monotonic() + HOLD_S, [])
        return
    came: list[int] = []

    def noted(signum: int, frame: Any) -> None:
        came.append(signum)
        signal.signal(signal.SIGINT, handler)  # a second Ctrl-C goes to the command alone
        handler(signum, frame)

    signal.signal(signal.SIGINT, noted)
    try:
        _sleep_until(time.monotonic() + HOLD_S, came)
    finally:
        if signal.getsignal(signal.SIGINT) is noted:
            signal.signal(signal.SIGINT, handler)


def _sleep_until(deadline: float, came: list[int]) -> None:
    while not came and time.monotonic() < deadline:  # short sleeps: each checks for the signal
        time.sleep(0.05)


class _HeldStream:
    def __init__(self, stream, pattern: re.Pattern[str]) -> None:
        self._stream = stream
        self._pattern = pattern
        self._pending = ""
        self._held = False

    def write(self, text: str) -> int:
        written = self._stream.write(text)
        self._stream.flush()
        self._pending += text
        while "\n" in self._pending:
            line, self._pending = self._pending.split("\n", 1)
            if not self._held and self._pattern.search(line):
                self._held = True
                _hold()
        return written

    def __getattr__(self, name: str):
        return getattr(self._stream, name)


if __name__ == "__main__":
    pattern, *args = sys.argv[1:]
    sys.stderr = _HeldStream(sys.stderr, re.compile(pattern))
    sys.argv = ["workbench", *args]
    runpy.run_module("workbench", run_name="__main__", alter_sys=True)
