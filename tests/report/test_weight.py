"""The report's weight: dense traces thinned without losing a peak, the HTML under 1.5 MB."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from workbench.figures.envelope import BUCKETS, envelope
from workbench.report import figures

HTML_LIMIT = 1_500_000
DENSE_SCENARIOS = ("fig2",)  # as tests/report/conftest.py draws them
DENSE_WORSTCASES = ("fixed",)


def test_envelope_keeps_every_bucket_extreme_and_the_exact_peak() -> None:
    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 40.0, 40_001)
    y = np.sin(2 * np.pi * 9.6 * t) + 0.1 * rng.standard_normal(t.size)
    y[12_345] = -7.25  # a one-sample spike, far narrower than a pixel
    ts, ys = envelope(t, y, buckets=500)
    assert ys.size <= 1000 and np.all(np.diff(ts) > 0)
    assert set(ts.tolist()) <= set(t.tolist())  # samples of the original, not averages
    assert np.max(np.abs(ys)) == np.max(np.abs(y)) == 7.25
    assert ys.min() == y.min() and ys.max() == y.max()
    edges = np.linspace(0, y.size, 501).astype(int)
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        inside = (ts >= t[a]) & (ts <= t[b - 1])
        assert ys[inside].max() == y[a:b].max() and ys[inside].min() == y[a:b].min()
    short_t, short_y = envelope(t[:100], y[:100])
    assert short_y.size == 100  # short traces are drawn as they are
    assert BUCKETS * 2 < t.size


def test_palette_png_is_smaller_and_keeps_the_picture() -> None:
    import io

    import matplotlib.pyplot as plt
    from PIL import Image

    fig, ax = plt.subplots(figsize=(6, 3))
    t = np.linspace(0, 40, 40_001)
    ax.plot(t, np.sin(2 * np.pi * 1.6 * t) * np.exp(-0.05 * t), lw=0.7)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120)
    plt.close(fig)
    original = buf.getvalue()
    small = figures.compress_png(original)
    assert len(small) < 0.6 * len(original)
    a = np.asarray(Image.open(io.BytesIO(original)).convert("RGB"), float)
    b = np.asarray(Image.open(io.BytesIO(small)).convert("RGB"), float)
    assert a.shape == b.shape
    assert np.mean(np.abs(a - b)) < 2.0  # of 255: the same to the eye


def _uri_bytes(path: Path) -> int:
    return 4 * math.ceil(path.stat().st_size / 3)  # base64 of the file


def test_dense_report_html_stays_under_the_limit(dense_rendered) -> None:
    """The rendered HTML plus the figures of a full run it does not draw (three more scenarios
    and one more worst case, each as heavy as one drawn) stays under 1.5 MB."""
    html = dense_rendered.paths.html.read_text()
    figs = dense_rendered.paths.figures
    (scenario,) = list(figs.glob("simulate-fig2.scenario.*"))
    (worst,) = list(figs.glob("worstcase-fixed.worstcase.*"))
    assert scenario.suffix == ".png" and worst.suffix == ".png"  # dense: raster, palette
    extra = (5 - len(DENSE_SCENARIOS)) * _uri_bytes(scenario)
    extra += (2 - len(DENSE_WORSTCASES)) * _uri_bytes(worst)
    size = len(html.encode()) + extra
    assert size <= HTML_LIMIT, f"{size / 1e6:.2f} MB"
    uris = re.findall(r'src="data:image/(?:png|svg\+xml);base64,', html)
    assert len(uris) >= len(DENSE_SCENARIOS) + len(DENSE_WORSTCASES)
    assert 'src="http' not in html and 'src="file' not in html
