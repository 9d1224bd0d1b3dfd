"""Dense traces thinned for drawing: every run's extremes, and the exact peak, are kept."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.figures.envelope import BUCKETS, envelope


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


def test_envelope_keeps_the_samples_of_a_short_trace_exactly() -> None:
    t = np.arange(10.0)
    y = np.array([0.0, 1.0, -2.0, 3.0, np.nan, 5.0, -6.0, 7.0, 8.0, -9.0])
    ts, ys = envelope(t, y, buckets=5)
    assert np.array_equal(ts, t) and np.array_equal(ys, y, equal_nan=True)


def test_envelope_refuses_traces_of_different_lengths() -> None:
    with pytest.raises(ValueError, match="same length, got 3 and 2"):
        envelope(np.zeros(3), np.zeros(2))
