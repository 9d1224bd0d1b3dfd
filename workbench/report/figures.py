"""Figures for the report: drawn by the figure modules from saved results, embedded as data URIs.

Each kind of figure has its own module in :mod:`workbench.figures` (owned with the results it
draws). This module only finds the drawing function, renders its matplotlib figure to SVG (or
PNG when the SVG would be large or much heavier than the PNG, as for dense traces; every PNG is
re-encoded with a palette of :data:`PNG_COLORS` colours, about a third of the size of
matplotlib's RGBA and the same to the eye for line art, so that the self-contained HTML stays
light; the figures whose format is known, :data:`DRAWN_AS`, are drawn in that one alone),
caches the file under ``reports/<study>/figures/`` keyed by the result's digest and the figure
code, and returns it ready to embed.

Figures are drawn under :data:`SVG_RC`: SVG text stays ``<text>`` in a font stack that
browsers and WeasyPrint resolve, instead of one glyph outline per character (about half of a
small figure's bytes). :func:`compact_svg` then writes coordinates to :data:`SVG_DIGITS`
decimals of a point and drops the indentation and metadata.
"""

from __future__ import annotations

import base64
import hashlib
import importlib
import inspect
import io
import re
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from workbench.results.outputs import atomic_write_bytes
from workbench.results.record import Result
from workbench.results.store import PACKAGE_DIR, ReportPaths

if TYPE_CHECKING:
    from matplotlib.typing import RcKeyType

#: Names a figure module may give its drawing function: ``f(result) -> matplotlib Figure``
#: or ``f(result, folder) -> [paths of the SVG/PNG files written]``.
DRAW_NAMES = ("figure", "make_figure", "plot", "draw")
#: SVG files above this size (after :func:`compact_svg`) are embedded as PNG instead (keeps the
#: HTML and PDF light).
SVG_LIMIT = 100_000
#: ... and so are SVGs more than this many times heavier than the figure's palette PNG.
SVG_OVER_PNG = 2.0
#: Colours of the palette PNGs are re-encoded with (line art: white, text, a few line colours
#: and their anti-aliased blends) ...
PNG_COLORS = 32
#: ... chosen by PIL's maximum coverage (the colours covering the most pixels), so that a small
#: marker of its own colour keeps it: a median cut spent the entries on blends of the most
#: frequent colours and drew a red star brown.
PNG_PALETTE = "MAXCOVERAGE"
#: Matplotlib settings figures are drawn and saved under: text as SVG ``<text>`` (not glyph
#: paths) in DejaVu Sans, matplotlib's own font that the layout is measured in, then fonts of
#: close width; fixed ids so that the same figure gives the same bytes; titles at the top of
#: their axes, where matplotlib would put them anyway (no figure has tick labels or an axis
#: label above its axes), without measuring every axes' ticks at each draw to decide it (a
#: scenario figure 1.31 -> 1.0 s, measured; the same pixels).
SVG_RC: dict[RcKeyType, Any] = {
    "svg.fonttype": "none",
    "font.family": ["sans-serif"],
    "font.sans-serif": ["DejaVu Sans", "Verdana", "Arial", "sans-serif"],
    "svg.hashsalt": "beam-workbench",
    "axes.titley": 1.0,
}
#: Decimals of a point (1/72 in) SVG coordinates are written with: 0.005 pt at most off.
SVG_DIGITS = 2
#: Attributes holding coordinates (a ``style``, a text or an id is never rewritten) and, in a
#: ``transform``, the functions whose numbers are coordinates or angles (not scale factors).
_GEOMETRY = re.compile(r'(\s(?:d|x|y|x1|x2|y1|y2|cx|cy|width|height|points|viewBox)=")([^"]*)"')
_TRANSFORM = re.compile(r'(\stransform="[^"]*)"')
_MOVE = re.compile(r"(?:rotate|translate)\([^)]*\)")
_DECIMAL = re.compile(r"-?\d*\.\d+")


@dataclass(frozen=True)
class Embedded:
    """A figure ready for ``<img src=...>``: a data URI, its alt text, and a caption."""

    uri: str
    alt: str
    caption: str = ""


@dataclass(frozen=True)
class Missing:
    """Why a figure is not shown (module absent, drawing failed, no data)."""

    reason: str
    caption: str = ""


def _drawer(module_name: str, names: tuple[str, ...]) -> tuple[Any, str]:
    try:
        module = importlib.import_module(f"workbench.figures.{module_name}")
    except ImportError as exc:
        return None, f"figure module workbench.figures.{module_name} not available ({exc})"
    for name in names:
        func = getattr(module, name, None)
        if callable(func):
            return func, ""
    return None, f"workbench.figures.{module_name} has none of {', '.join(names)}()"


def _code_key(module_name: str) -> str:
    digest = hashlib.sha256()
    for path in (
        PACKAGE_DIR / "figures" / "__init__.py",
        PACKAGE_DIR / "figures" / "envelope.py",
        PACKAGE_DIR / "figures" / f"{module_name}.py",
    ):
        if path.is_file():
            digest.update(path.read_bytes())
    import matplotlib

    digest.update(matplotlib.__version__.encode())
    return digest.hexdigest()[:12]


def _call(func: Any, result: Result, folder: Path, options: dict[str, Any]) -> Any:
    """``func(result)`` returning a Figure, or ``func(result, folder)`` writing files; each of
    *options* (``formats``: the one :data:`DRAWN_AS` names) passed where *func* takes it."""
    params = list(inspect.signature(func).parameters.values())
    kwargs = {k: v for k, v in options.items() if k in {p.name for p in params}}
    positional = [p for p in params if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    if len(positional) >= 2 and positional[1].name not in kwargs:
        return func(result, folder, **kwargs)
    return func(result, **kwargs)


def compress_png(payload: bytes, colors: int = PNG_COLORS) -> bytes:
    """*payload* (a PNG) as an optimised palette PNG of *colors* colours, if that is smaller.

    The palette is chosen by :data:`PNG_PALETTE`, without dithering (see :data:`PNG_COLORS`).
    """
    from PIL import Image

    with Image.open(io.BytesIO(payload)) as image:
        rgb = image.convert("RGB")
    paletted = rgb.quantize(
        colors=colors, method=Image.Quantize[PNG_PALETTE], dither=Image.Dither.NONE
    )
    buf = io.BytesIO()
    paletted.save(buf, format="PNG", optimize=True)
    return buf.getvalue() if buf.tell() < len(payload) else payload


def compact_svg(payload: bytes, digits: int = SVG_DIGITS) -> bytes:
    """*payload* (a matplotlib SVG) with coordinates rounded to *digits* decimals, lighter.

    Numbers inside geometry attributes (path data, positions, sizes, transforms) are rounded;
    whitespace between tags, inside path data and the ``<metadata>`` block are dropped. Text,
    styles and ids are left as they are, so the picture and its words are unchanged.
    """

    def number(match: re.Match[str]) -> str:
        text = f"{float(match.group()):.{digits}f}"
        text = text.rstrip("0").rstrip(".") if "." in text else text
        return "0" if text == "-0" else text

    def rounded(match: re.Match[str]) -> str:
        return _DECIMAL.sub(number, match.group())

    def attribute(match: re.Match[str]) -> str:
        value = _DECIMAL.sub(number, match.group(2))
        if match.group(1).lstrip() == 'd="':  # "M 1 2 \nL 3 4 \nz" -> "M1 2L3 4z"
            value = re.sub(r"\s*([A-Za-z])\s*", r"\1", " ".join(value.split()))
        return f'{match.group(1)}{value}"'

    svg = payload.decode("utf-8")
    svg = re.sub(r"<metadata>.*?</metadata>", "", svg, flags=re.S)
    svg = re.sub(r">\s+<", "><", svg)
    svg = _TRANSFORM.sub(lambda m: _MOVE.sub(rounded, m.group()), svg)
    return _GEOMETRY.sub(attribute, svg).encode("utf-8")


def _choose(svg: bytes | None, png: bytes | None) -> tuple[bytes, str] | None:
    """The compacted *svg* when it is light enough, else *png* as a palette PNG.

    The SVG is kept when it has at most :data:`SVG_LIMIT` bytes and outweighs the palette PNG
    at most :data:`SVG_OVER_PNG` times (dense traces are thousands of coordinates against a
    few hundred pixel columns: those are embedded as PNG). None when neither was drawn.
    """
    small = None if svg is None else compact_svg(svg)
    raster = None if png is None else compress_png(png)
    if small is not None and (
        raster is None or len(small) <= min(SVG_LIMIT, SVG_OVER_PNG * len(raster))
    ):
        return small, "svg"
    return None if raster is None else (raster, "png")


#: Drawing functions (by name) whose figures are drawn in one format only, the one
#: :func:`_choose` keeps for them, instead of in both only to drop one (each drawing costs about
#: as much as building the figure; measured on the paper study's nine figures of these
#: functions, the same bytes, and prerendering all its figures 2.1 to 3.4 CPU-s less of about
#: 17, twice alternated): line art of few points as SVG (one above :data:`SVG_LIMIT` is drawn as
#: PNG too, and the PNG taken), the figures of dense traces as PNG. A function that writes its
#: files itself is asked for that format alone (``formats``): the scenario figures, whose twelve
#: dense traces make an SVG several times :data:`SVG_LIMIT` (about 300 kB compacted for a 40 s
#: scenario), which :func:`_choose` never keeps. Figures of the other functions are drawn in both.
DRAWN_AS: dict[str, str] = {
    "mode_shapes_figure": "svg",
    "pareto_figure": "svg",
    "sweep_figure": "svg",
    "bracket_figure": "svg",
    "region_figure": "svg",
    "overlay_figure": "png",
    "worstcase_figure": "png",
    "scenario_figure": "png",
}


def _render(fig: Any, only: str | None = None) -> tuple[bytes, str] | None:
    """A matplotlib Figure drawn as SVG and as PNG, one of them chosen by :func:`_choose`; with
    *only* (``"svg"`` or ``"png"``, see :data:`DRAWN_AS`) drawn in that format alone (an SVG
    above :data:`SVG_LIMIT` as PNG too, which is taken, as :func:`_choose` would)."""
    svg = None
    if only != "png":
        buf = io.BytesIO()
        fig.savefig(buf, format="svg", bbox_inches="tight", metadata={"Date": None})
        svg = buf.getvalue()
        if only == "svg":
            small = compact_svg(svg)
            if len(small) <= SVG_LIMIT:
                return small, "svg"
            svg = None  # above the limit: _choose would drop it (not compacted twice)
    png = io.BytesIO()
    fig.savefig(png, format="png", dpi=150, bbox_inches="tight")
    return _choose(svg, png.getvalue())


def _pick(files: list[Path]) -> tuple[bytes, str] | None:
    """The SVG or the PNG among written *files*, chosen by :func:`_choose`."""
    by_ext = {f.suffix.lstrip("."): f for f in files if f.is_file()}
    svg, png = by_ext.get("svg"), by_ext.get("png")
    return _choose(
        None if svg is None else svg.read_bytes(), None if png is None else png.read_bytes()
    )


def _scratch(paths: ReportPaths) -> Path:
    paths.figures.mkdir(parents=True, exist_ok=True)
    return paths.figures


def embed_file(path: Path, alt: str, caption: str = "") -> Embedded:
    """A saved SVG or PNG file as an :class:`Embedded` data URI."""
    mime = "image/svg+xml" if path.suffix == ".svg" else "image/png"
    payload = base64.b64encode(path.read_bytes()).decode("ascii")
    return Embedded(uri=f"data:{mime};base64,{payload}", alt=alt, caption=caption)


def figure(
    paths: ReportPaths,
    *,
    module: str,
    step: str,
    result: Result | None,
    digest: str,
    alt: str,
    caption: str = "",
    names: tuple[str, ...] = DRAW_NAMES,
    tag: str = "",
) -> Embedded | Missing:
    """Draw (or reuse) one figure of a step's saved result.

    Parameters
    ----------
    paths
        The study's report paths (the cache lives in ``paths.figures``).
    module
        Figure module name inside :mod:`workbench.figures`, e.g. ``"scenario"``.
    step
        The step whose result is drawn (part of the cache file name).
    result
        The saved result, or None when the step has none.
    digest
        The saved result's digest (part of the cache key).
    alt, caption
        Alternative text and caption of the figure.
    names
        Function names to look for in the module.
    tag
        Distinguishes several figures of one module for the same step.
    """
    if result is None:
        return Missing("no saved result", caption)
    func, reason = _drawer(module, names)
    if func is None:
        return Missing(reason, caption)
    only = DRAWN_AS.get(getattr(func, "__name__", ""))
    recipe = (
        f"{digest}|{_code_key(module)}|{SVG_LIMIT}|{SVG_OVER_PNG}|{PNG_COLORS}|{PNG_PALETTE}|"
        f"{SVG_DIGITS}|{sorted(SVG_RC.items())}|{names}|{only}"
    )
    key = hashlib.sha256(recipe.encode()).hexdigest()[:12]
    stem = f"{step}.{module}" + (f"-{tag}" if tag else "")
    for ext in ("svg", "png"):
        cached = paths.figures / f"{stem}.{key}.{ext}"
        if cached.is_file():
            return embed_file(cached, alt, caption)
    import matplotlib

    try:
        with (
            tempfile.TemporaryDirectory(prefix=".draw-", dir=_scratch(paths)) as tmp,
            matplotlib.rc_context(SVG_RC),
        ):
            drawn = _call(func, result, Path(tmp), {} if only is None else {"formats": (only,)})
            if isinstance(drawn, str | Path):
                drawn = [drawn]
            if isinstance(drawn, list | tuple):
                picked = _pick([Path(p) for p in drawn])
            else:
                picked = None if drawn is None else _render(drawn, only)
    except Exception as exc:  # a drawing bug must not take the whole report down
        return Missing(f"drawing failed: {type(exc).__name__}: {exc}", caption)
    if picked is None:
        return Missing("nothing to draw for this result", caption)
    payload, ext = picked
    target = paths.figures / f"{stem}.{key}.{ext}"
    for stale in paths.figures.glob(f"{stem}.*"):
        stale.unlink(missing_ok=True)
    atomic_write_bytes(target, payload)
    return embed_file(target, alt, caption)


@dataclass(frozen=True)
class Spec:
    """Which figure module draws results of one kind, and its drawing function's name."""

    module: str
    names: tuple[str, ...]


#: Result kind -> the figure drawn from it (in the format :data:`DRAWN_AS` names for its
#: function, where it names one).
SPECS: dict[str, Spec] = {
    "modes": Spec("modes", ("mode_shapes_figure",)),
    "simulate": Spec("scenario", ("scenario_figure",)),
    "prove": Spec("spr_region", ("spr_region_figure",)),
    "worstcase": Spec("worstcase", ("worstcase_figure",)),
    "sweep": Spec("sweep", ("sweep_figure",)),
}


#: Result kind -> the further figures the report draws from it, each ``(module, drawing
#: function)``, cached under the function's name (:func:`named`). The run's workers draw them
#: with the step's own figure (:func:`prerender`): drawn at rendering time instead, after the
#: last step, the four of the default study took 2.6 s of a cold run's serial tail.
NAMED: dict[str, tuple[tuple[str, str], ...]] = {
    "worstcase_bounds": (("bounds", "bracket_figure"), ("bounds", "region_figure")),
    "design": (("redesign", "pareto_figure"),),
    "redesign-scenarios": (("redesign", "overlay_figure"),),
}


def for_result(
    paths: ReportPaths,
    *,
    step: str,
    result: Result | None,
    digest: str,
    alt: str = "",
    caption: str = "",
) -> Embedded | Missing:
    """The figure of a step's result, by the result's kind (see :data:`SPECS`)."""
    if result is None:
        return Missing("no saved result", caption)
    spec = SPECS.get(result.kind)
    if spec is None:
        return Missing(f"no figure is drawn from {result.kind!r} results", caption)
    return figure(
        paths,
        module=spec.module,
        step=step,
        result=result,
        digest=digest,
        alt=alt,
        caption=caption,
        names=(*spec.names, *DRAW_NAMES),
    )


#: What drawing a figure imports besides its module: matplotlib's raster and SVG back ends and
#: PIL (the palette PNGs).
DRAWING_MODULES = (
    "matplotlib.backends.backend_agg",
    "matplotlib.backends.backend_svg",
    "PIL.Image",
)


def preload() -> None:
    """Import every figure module of :data:`SPECS` and :data:`NAMED` and what drawing needs.

    ``workbench run`` calls it once before forking the processes that compute its steps (each
    draws its step's figure, :func:`prerender`), so that matplotlib is imported once per run
    instead of once per step.
    """
    modules = {*(s.module for s in SPECS.values()), *(m for f in NAMED.values() for m, _ in f)}
    for name in (*DRAWING_MODULES, *(f"workbench.figures.{m}" for m in sorted(modules))):
        importlib.import_module(name)


def named(
    paths: ReportPaths,
    *,
    module: str,
    name: str,
    step: str,
    result: Result | None,
    digest: str,
    alt: str = "",
    caption: str = "",
) -> Embedded | Missing:
    """The figure that *module*'s function *name* draws of a step's result (see :data:`NAMED`)."""
    return figure(
        paths,
        module=module,
        step=step,
        result=result,
        digest=digest,
        alt=alt,
        caption=caption,
        names=(name,),
        tag=name,
    )


def prerender(paths: ReportPaths, step: str, result: Result, digest: str) -> None:
    """Draw a freshly computed step's figures into the cache (so rendering only embeds them):
    its own (:data:`SPECS`) and the further ones the report draws of it (:data:`NAMED`)."""
    if result.kind in SPECS:
        for_result(paths, step=step, result=result, digest=digest)
    for module, name in NAMED.get(result.kind, ()):
        named(paths, module=module, name=name, step=step, result=result, digest=digest)
