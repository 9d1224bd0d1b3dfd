"""Load the report in a real headless Chromium and say what a reader's browser would see.

Talks the DevTools protocol over ``--remote-debugging-pipe`` (file descriptors 3 and 4,
NUL-separated JSON), so nothing beyond the standard library and a ``chromium`` binary is
needed. Used by the tests (console errors, broken images, horizontal overflow on a phone) and
for looking at the page (screenshots).
"""

from __future__ import annotations

import base64
import fcntl
import json
import os
import select
import shutil
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--no-default-browser-check",
    "--remote-debugging-pipe",
)

_PROBE = """JSON.stringify({
  images: document.images.length,
  broken: Array.from(document.images)
    .filter(i => !i.complete || i.naturalWidth === 0).map(i => i.alt || i.src.slice(0, 40)),
  scrollWidth: document.documentElement.scrollWidth,
  innerWidth: window.innerWidth,
  sections: Array.from(document.querySelectorAll('section[id]')).map(s => s.id),
  offsets: Object.fromEntries(Array.from(document.querySelectorAll('section[id]'))
    .map(s => [s.id, Math.round(s.getBoundingClientRect().top + window.scrollY)])),
  title: document.title,
  raster: Array.from(document.images)
    .filter(i => i.src.startsWith('data:image/png') && i.clientWidth > 0)
    .map(i => [i.alt || i.src.slice(0, 40), i.naturalWidth, i.clientWidth])
})"""


def find_chromium() -> str | None:
    """Path of a Chromium binary (``chromium``, ``chromium-browser``, ...), or None."""
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        path = shutil.which(name)
        if path:
            return path
    return None


@dataclass
class PageCheck:
    """What the browser saw: errors, images, layout width, section ids."""

    console_errors: list[str] = field(default_factory=list)
    images: int = 0
    broken_images: list[str] = field(default_factory=list)
    scroll_width: int = 0
    viewport_width: int = 0
    sections: list[str] = field(default_factory=list)
    offsets: dict[str, int] = field(default_factory=dict)  # section id -> px from the top
    title: str = ""
    raster: list[tuple[str, int, int]] = field(default_factory=list)  # PNGs: alt, natural, shown

    @property
    def raster_density(self) -> float:
        """Smallest ratio of a PNG's own pixels to the CSS pixels it is shown on (inf: none)."""
        return min((n / shown for _, n, shown in self.raster), default=float("inf"))

    @property
    def overflow_px(self) -> int:
        """How far the page is wider than the viewport (0: no horizontal scrolling)."""
        return max(0, self.scroll_width - self.viewport_width)


class _Pipe:
    def __init__(self, proc: subprocess.Popen[bytes], read_fd: int, write_fd: int) -> None:
        self.proc, self.read_fd, self.write_fd = proc, read_fd, write_fd
        self.buffer = b""
        self.next_id = 0
        self.events: list[dict[str, Any]] = []

    def send(self, method: str, params: dict[str, Any] | None = None, session: str = "") -> int:
        """Send one DevTools command; return its id."""
        self.next_id += 1
        msg: dict[str, Any] = {"id": self.next_id, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        os.write(self.write_fd, json.dumps(msg).encode() + b"\0")
        return self.next_id

    def _read_one(self, deadline: float) -> dict[str, Any]:
        while b"\0" not in self.buffer:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError("chromium did not answer in time")
            ready, _, _ = select.select([self.read_fd], [], [], left)
            if ready:
                chunk = os.read(self.read_fd, 1 << 20)
                if not chunk:
                    raise RuntimeError("chromium closed the DevTools pipe")
                self.buffer += chunk
        raw, self.buffer = self.buffer.split(b"\0", 1)
        message: dict[str, Any] = json.loads(raw)
        return message

    def call(
        self,
        method: str,
        params: dict[str, Any] | None = None,
        session: str = "",
        timeout: float = 30.0,
    ) -> dict[str, Any]:
        """Send a command and wait for its answer, keeping events that arrive meanwhile."""
        wanted = self.send(method, params, session)
        deadline = time.monotonic() + timeout
        while True:
            msg = self._read_one(deadline)
            if msg.get("id") == wanted:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                result: dict[str, Any] = msg.get("result", {})
                return result
            self.events.append(msg)

    def wait_event(self, method: str, timeout: float = 30.0) -> dict[str, Any]:
        """The first event called *method* (already received or still to come)."""
        for i, msg in enumerate(self.events):
            if msg.get("method") == method:
                return self.events.pop(i)
        deadline = time.monotonic() + timeout
        while True:
            msg = self._read_one(deadline)
            if msg.get("method") == method:
                return msg
            self.events.append(msg)


def _errors(events: list[dict[str, Any]]) -> list[str]:
    out = []
    for e in events:
        method, p = e.get("method"), e.get("params", {})
        if method == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
            out.append(" ".join(str(a.get("value", a.get("description", ""))) for a in p["args"]))
        elif method == "Runtime.exceptionThrown":
            out.append(str(p.get("exceptionDetails", {}).get("text", "exception")))
        elif method == "Log.entryAdded" and p.get("entry", {}).get("level") == "error":
            out.append(str(p["entry"].get("text", "")))
    return out


def inspect_page(
    path: str | Path,
    *,
    width: int = 1280,
    height: int = 900,
    screenshot: str | Path | None = None,
    chromium: str | None = None,
    timeout: float = 60.0,
) -> PageCheck:
    """Open *path* in headless Chromium at a *width* x *height* viewport and probe it.

    Parameters
    ----------
    path
        The HTML file.
    width, height
        Viewport in CSS pixels (below 600 px wide the page is emulated as a phone).
    screenshot
        Where to write a full-page PNG, if wanted.
    chromium
        The browser binary (default :func:`find_chromium`).
    timeout
        Seconds to wait for the browser at each step.
    """
    binary = chromium or find_chromium()
    if binary is None:
        raise FileNotFoundError("no chromium binary on PATH")
    profile = tempfile.mkdtemp(prefix="workbench-chromium-")
    to_child_r, to_child_w = os.pipe()
    from_child_r, from_child_w = os.pipe()
    high_r = fcntl.fcntl(to_child_r, fcntl.F_DUPFD, 64)
    high_w = fcntl.fcntl(from_child_w, fcntl.F_DUPFD, 64)

    def wire() -> None:  # runs in the child: the DevTools pipe lives on fds 3 and 4
        os.dup2(high_r, 3)
        os.dup2(high_w, 4)

    proc = subprocess.Popen(
        [binary, *FLAGS, f"--user-data-dir={profile}", "about:blank"],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        pass_fds=(3, 4),
        preexec_fn=wire,
    )
    for fd in (to_child_r, from_child_w, high_r, high_w):
        os.close(fd)
    pipe = _Pipe(proc, from_child_r, to_child_w)
    try:
        target = pipe.call("Target.createTarget", {"url": "about:blank"}, timeout=timeout)
        session = pipe.call(
            "Target.attachToTarget", {"targetId": target["targetId"], "flatten": True}
        )["sessionId"]
        for method in ("Runtime.enable", "Log.enable", "Page.enable"):
            pipe.call(method, session=session)
        pipe.call(
            "Emulation.setDeviceMetricsOverride",
            {"width": width, "height": height, "deviceScaleFactor": 1, "mobile": width < 600},
            session=session,
        )
        url = Path(path).resolve().as_uri()
        pipe.call("Page.navigate", {"url": url}, session=session, timeout=timeout)
        pipe.wait_event("Page.loadEventFired", timeout=timeout)
        probe = pipe.call(
            "Runtime.evaluate", {"expression": _PROBE, "returnByValue": True}, session=session
        )
        seen = json.loads(probe["result"]["value"])
        if screenshot is not None:
            metrics = pipe.call("Page.getLayoutMetrics", session=session)
            size = metrics.get("cssContentSize") or metrics["contentSize"]
            shot = pipe.call(
                "Page.captureScreenshot",
                {
                    "format": "png",
                    "captureBeyondViewport": True,
                    "clip": {"x": 0, "y": 0, "width": width, "height": size["height"], "scale": 1},
                },
                session=session,
                timeout=timeout,
            )
            Path(screenshot).write_bytes(base64.b64decode(shot["data"]))
        time.sleep(0.2)  # late console messages
        pipe.call("Runtime.evaluate", {"expression": "1"}, session=session)
        return PageCheck(
            console_errors=_errors(pipe.events),
            images=int(seen["images"]),
            broken_images=list(seen["broken"]),
            scroll_width=int(seen["scrollWidth"]),
            viewport_width=int(seen["innerWidth"]),
            sections=list(seen["sections"]),
            offsets={str(k): int(v) for k, v in seen["offsets"].items()},
            title=str(seen["title"]),
            raster=[(str(a), int(n), int(w)) for a, n, w in seen["raster"]],
        )
    finally:
        try:
            pipe.send("Browser.close")
            proc.wait(timeout=10)
        except (OSError, subprocess.TimeoutExpired):
            proc.kill()
            proc.wait()
        os.close(from_child_r)
        os.close(to_child_w)
        shutil.rmtree(profile, ignore_errors=True)
