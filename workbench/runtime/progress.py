"""Progress lines for long work, written to stderr (stdout stays reserved for results/JSON)."""

from __future__ import annotations

import sys
import time


class Progress:
    """``with Progress("search", total=400) as p: p.step("start 2")`` prints timed lines."""

    def __init__(self, label: str, total: int | None = None, *, quiet: bool = False) -> None:
        self.label = label
        self.total = total
        self.count = 0
        self.quiet = quiet
        self.t0 = time.perf_counter()
        self._last = 0.0

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        if not self.quiet and exc[0] is None:
            self._emit(f"done in {time.perf_counter() - self.t0:.1f} s", force=True)

    def step(self, message: str = "", *, advance: int = 1, force: bool = False) -> None:
        self.count += advance
        self._emit(message, force=force)

    def _emit(self, message: str, *, force: bool = False) -> None:
        if self.quiet:
            return
        now = time.perf_counter()
        if not force and now - self._last < 0.5 and self.count != self.total:
            return
        self._last = now
        where = f"{self.count}/{self.total}" if self.total else f"{self.count}"
        print(f"[{self.label} {where}] {message}".rstrip(), file=sys.stderr, flush=True)
