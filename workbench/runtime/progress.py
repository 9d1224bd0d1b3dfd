"""Progress for long work, written to stderr (stdout stays reserved for results/JSON).

On a terminal a :class:`Progress` with a known total draws one bar that it redraws in place:
the count, the share done, the time elapsed and an estimate of the time left (ETA), like tqdm.
Lines given with ``force=True`` (a finished step, a result) are kept above the bar. In a pipe, a
log file, or under ``--json`` (see :func:`plain_lines`) every update is one plain line instead,
``[label count/total] message``, which scripts and tests read.
"""

from __future__ import annotations

import contextlib
import shutil
import sys
import time
from collections.abc import Iterator

__all__ = ["Progress", "plain_lines"]

_PLAIN = [False]
BAR_WIDTH = 24
REDRAW_S = 0.1


@contextlib.contextmanager
def plain_lines(active: bool = True) -> Iterator[None]:
    """While active, every :class:`Progress` writes plain lines, even on a terminal."""
    before = _PLAIN[0]
    _PLAIN[0] = before or active
    try:
        yield
    finally:
        _PLAIN[0] = before


def _clock(seconds: float) -> str:
    seconds = max(0, int(round(seconds)))
    hours, rest = divmod(seconds, 3600)
    return f"{hours}:{rest // 60:02d}:{rest % 60:02d}" if hours else f"{rest // 60}:{rest % 60:02d}"


class Progress:
    """``with Progress("search", total=400) as p: p.step("start 2")`` reports progress.

    Parameters
    ----------
    label : str
        What is progressing (``design``, ``run``, ``worstcase ocp mrac_smc/peak``).
    total : int, optional
        How many steps make the whole; without it no bar or ETA is shown.
    quiet : bool
        Write nothing.
    """

    def __init__(self, label: str, total: int | None = None, *, quiet: bool = False) -> None:
        self.label = label
        self.total = total
        self.count = 0
        self.quiet = quiet
        self.t0 = time.perf_counter()
        self._last = 0.0
        self._drawn = False
        stream = sys.stderr
        self.bar = bool(total and not _PLAIN[0] and getattr(stream, "isatty", lambda: False)())

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        if self.quiet:
            return
        if exc[0] is None:
            self._emit(f"done in {time.perf_counter() - self.t0:.1f} s", force=True)
        if self._drawn:  # stopped before the total (or interrupted): keep the bar as it is
            print(file=sys.stderr, flush=True)
            self._drawn = False

    def step(self, message: str = "", *, advance: int = 1, force: bool = False) -> None:
        self.count += advance
        self._emit(message, force=force)

    def line(self) -> str:
        """The bar as it reads now, e.g. ``[design 12/48] ######------ 25% 0:35<1:45 msg``."""
        total = self.total or 0
        share = min(1.0, self.count / total) if total else 0.0
        filled = int(round(share * BAR_WIDTH))
        elapsed = time.perf_counter() - self.t0
        eta = "?" if self.count <= 0 else _clock(elapsed / self.count * max(0, total - self.count))
        return (
            f"[{self.label} {self.count}/{total}] {'#' * filled}{'-' * (BAR_WIDTH - filled)} "
            f"{100 * share:3.0f}% {_clock(elapsed)} elapsed, ETA {eta}"
        )

    def _emit(self, message: str, *, force: bool = False) -> None:
        if self.quiet:
            return
        now = time.perf_counter()
        if self.bar:
            self._draw(message, now, force)
            return
        if not force and now - self._last < 0.5 and self.count != self.total:
            return
        self._last = now
        where = f"{self.count}/{self.total}" if self.total else f"{self.count}"
        print(f"[{self.label} {where}] {message}".rstrip(), file=sys.stderr, flush=True)

    def _draw(self, message: str, now: float, force: bool) -> None:
        done = self.count == self.total
        if not force and not done and now - self._last < REDRAW_S:
            return
        self._last = now
        width = shutil.get_terminal_size((100, 24)).columns
        text = "\r\x1b[K"
        if force and message:  # a line worth keeping goes above the bar
            text += f"[{self.label}] {message}"[: width - 1] + "\n"
            message = ""
        bar = self.line() + (f" {message}" if message else "")
        text += bar[: width - 1]
        if done and force:
            text += "\n"
        print(text, end="", file=sys.stderr, flush=True)
        self._drawn = not (done and force)
