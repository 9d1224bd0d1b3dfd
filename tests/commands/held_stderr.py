"""Run ``python -m workbench ARGS`` and hold it for a while after it prints a stderr line that
matches PATTERN, so that a signal sent on that line always finds it still at work.

Usage: ``python held_stderr.py PATTERN ARGS...``. Used by the interrupt tests: without the
hold, a warm cache can finish the remaining work between the line and the signal, and the
test would race the command. The hold is a sleep inside the progress write, i.e. inside the
work itself, so an interrupt there takes the command's own path (exit 130, no output). It
ends as soon as the signal has come, so the test waits for the command, not for the hold.

The hold is armed (its SIGINT handler installed) before the line leaves the process: the test
sends the signal the moment it reads the line, and a signal that came between the write and
the arming would reach the command unseen, which then stops at once and writes its own last
line through this stream, where the still-pending matched line would start a hold that no
signal ends (the full :data:`HOLD_S` lost: 3 of 6 cold runs of ``simulate`` measured here).
"""

from __future__ import annotations

import contextlib
import re
import runpy
import signal
import sys
import time
from collections.abc import Iterator
from typing import Any

HOLD_S = 20.0  # the signal arrives within milliseconds; this only has to outlast it
RAN_OUT = "held_stderr: the hold ran out without a SIGINT"


@contextlib.contextmanager
def _armed() -> Iterator[list[int]]:
    """Note a SIGINT in the list it yields, then go on with the command's own handler.

    The command's handler runs as it would have: a handler that raises ``KeyboardInterrupt``
    ends the hold there; one that only notes the signal (a deferred interrupt, inside compiled
    work) returns, and the hold ends then instead of sleeping out HOLD_S, so the command goes on
    to its own interruption path at once. Where SIGINT is ignored or default there is nothing
    to wrap: the list stays empty and the hold is the plain sleep.
    """
    came: list[int] = []
    handler = signal.getsignal(signal.SIGINT)
    if not callable(handler):
        yield came
        return

    def noted(signum: int, frame: Any) -> None:
        came.append(signum)
        signal.signal(signal.SIGINT, handler)  # a second Ctrl-C goes to the command alone
        handler(signum, frame)

    signal.signal(signal.SIGINT, noted)
    try:
        yield came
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
        *lines, self._pending = (self._pending + text).split("\n")
        if self._held or not any(self._pattern.search(line) for line in lines):
            written = self._stream.write(text)
            self._stream.flush()
            return written
        self._held = True  # once: the command's later lines (its own Ctrl-C message) pass
        with _armed() as came:  # before the line is out: the signal cannot come unseen
            written = self._stream.write(text)
            self._stream.flush()
            _sleep_until(time.monotonic() + HOLD_S, came)
        if not came:  # the test fails on this line: the signal did not end the hold
            self._stream.write(f"{RAN_OUT}\n")
            self._stream.flush()
        return written

    def __getattr__(self, name: str):
        return getattr(self._stream, name)


if __name__ == "__main__":
    pattern, *args = sys.argv[1:]
    sys.stderr = _HeldStream(sys.stderr, re.compile(pattern))
    sys.argv = ["workbench", *args]
    runpy.run_module("workbench", run_name="__main__", alter_sys=True)
