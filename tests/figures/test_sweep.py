"""The sweep figure, drawn from a saved ``sweep`` result alone (grids and plain Monte Carlo)."""

from __future__ import annotations

from typing import Any

import numpy as np

from workbench.figures.sweep import LABELS, sweep_figure


def _point(eta: float, a: float, scale: float, status: str = "done") -> dict[str, Any]:
    metrics = {
        c: {"rms_after_on": scale * k * 1e-3, "control_rms": scale * k}
        for k, c in ((1.0, "mrac"), (2.0, "fixed"))
    }
    return {"params": {"smc.eta": eta, "smc.a": a}, "metrics": metrics, "status": status}


def test_one_line_per_controller_and_combination_of_the_other_parameters(
    saved: Any, plain: Any, lines: Any
) -> None:
    points = [_point(eta, a, eta * a) for a in (1.0, 2.0) for eta in (0.5, 1.0, 1.5)]
    points[-1] = {**points[-1], "metrics": None, "status": "failed"}
    data = {"points": points, "params": ["smc.eta", "smc.a"], "scenario": "fig2", "seeds": 0}
    fig = sweep_figure(saved("sweep", data), metric="rms_after_on")
    plain(fig)
    left, right = fig.axes
    eta = np.array([0.5, 1.0, 1.5])
    for ax, unit_scale in ((left, 1e3), (right, 1.0)):
        drawn = lines(ax)
        assert len(drawn) == 4  # (fixed, mrac) x (a=1, a=2), the controllers' order
        for (x, y), (k, a) in zip(
            drawn, ((2.0, 1.0), (2.0, 2.0), (1.0, 1.0), (1.0, 2.0)), strict=True
        ):
            assert np.array_equal(x, eta)
            metric = 1e-3 if ax is left else 1.0
            expected = eta * a * k * metric * unit_scale
            if a == 2.0:
                expected[-1] = np.nan  # the failed point is a gap
            assert np.array_equal(y, expected, equal_nan=True)
    labels = [t.get_text() for t in left.get_legend().get_texts()]
    assert labels == [f"{LABELS[c]} (a={a:g})" for c in ("fixed", "mrac") for a in (1.0, 2.0)]
    assert left.get_xlabel() == "smc.eta" and left.get_ylabel() == "rms_after_on (mm)"
    assert right.get_ylabel() == "control_rms (V)"
    assert fig.get_suptitle() == "fig2: sweep over smc.eta, smc.a (1 of 6 points missing or failed)"


def test_a_plain_monte_carlo_run_draws_histograms_of_the_seeds(saved: Any, plain: Any) -> None:
    samples = np.array([1.0, 2.0, 2.5, 3.0, np.inf, 4.0]) * 1e-3
    points = [{"params": {}, "metrics": {"mrac": {}}, "status": "done"}]
    data = {"points": points, "params": [], "scenario": "fig3", "seeds": 6}
    result = saved(
        "sweep",
        data,
        {"mrac.rms_after_on": samples, "mrac.control_rms": samples * 1e3},
    )
    fig = sweep_figure(result)
    plain(fig)
    left, right = fig.axes
    counts = [patch.get_height() for patch in left.patches]
    assert sum(counts) == 5  # every finite seed, once
    assert left.get_xlabel() == "rms_after_on (mm)" and left.get_ylabel() == "seeds"
    assert right.get_xlabel() == "control_rms (V)"
    assert fig.get_suptitle() == "fig3: sweep over noise seeds, distribution over 6 noise seeds"
