"""Run ``python -m workbench ARGS`` and hold it for a while after it prints a stderr line that
matches PATTERN, so that a signal sent on that line always finds it still at work.

Usage: ``python held_stderr.py PATTERN ARGS...``. Used by the interrupt tests: without the
hold, a warm cache can finish the remaining work between the line and the signal, and the
test would race the command. The hold is a sleep inside the progress write, i.e. inside the
work itself, so an interrupt there takes the command's own path (exit 130, no output).
"""

from __future__ import annotations

import re
import runpy
import sys
import time

HOLD_S = 20.0  # the signal arrives within milliseconds; this only has to outlast it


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
                deadline = time.monotonic() + HOLD_S
                while time.monotonic() < deadline:  # short sleeps: a deferred SIGINT still ends it
                    time.sleep(0.05)
        return written

    def __getattr__(self, name: str):
        return getattr(self._stream, name)


if __name__ == "__main__":
    pattern, *args = sys.argv[1:]
    sys.stderr = _HeldStream(sys.stderr, re.compile(pattern))
    sys.argv = ["workbench", *args]
    runpy.run_module("workbench", run_name="__main__", alter_sys=True)
