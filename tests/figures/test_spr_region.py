"""The SPR-region figure, drawn from the ``spr_region_*`` arrays of a saved ``prove`` result."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

import workbench.figures.spr_region as spr_region
from workbench.errors import ParameterError
from workbench.figures.spr_region import spr_region_figure


def test_spr_points_boundaries_and_the_design_point(
    saved: Any, plain: Any, lines: Any, caught: Any, tmp_path: Path
) -> None:
    figures = caught(spr_region)
    zeta = np.array([0.1, 0.4, 0.7])
    omega = np.array([2.0, 5.0])
    spr = np.array([[0, 0], [0, 1], [1, 1]])
    arrays = {
        "spr_region_zeta": zeta,
        "spr_region_omega": omega,
        "spr_region_spr": spr,
        "spr_region_design": np.array([3.0, 0.5, 4.0]),
    }
    paths = spr_region_figure(saved("prove", {}, arrays), tmp_path / "new")
    assert [p.name for p in paths] == ["spr_region.png", "spr_region.svg"]
    (fig,) = figures
    plain(fig)
    (ax,) = fig.axes
    inside, outside = (np.asarray(c.get_offsets()) for c in ax.collections)
    Z, W = np.meshgrid(zeta, omega, indexing="ij")
    mask = spr.astype(bool)
    assert np.array_equal(inside, np.column_stack([Z[mask], W[mask]]))
    assert np.array_equal(outside, np.column_stack([Z[~mask], W[~mask]]))
    *bounds, (dx, dy) = lines(ax)
    for (x, y), p in zip(bounds, (1.5, 3.0, 6.0), strict=True):
        assert np.allclose(y * 2 * x, p, rtol=1e-12, atol=0)  # 2 zeta_m omega_m = p0
    assert np.array_equal(dx, [0.5]) and np.array_equal(dy, [4.0])
    assert ax.get_xlabel() == "reference damping zeta_m"
    assert ax.get_ylabel() == "reference natural frequency omega_m (rad/s)"
    assert ax.get_xlim() == (0.1, 0.7) and ax.get_ylim() == (2.0, 5.0)


def test_a_result_without_the_arrays_is_a_parameter_error(saved: Any, tmp_path: Path) -> None:
    with pytest.raises(ParameterError, match="missing \\['spr_region_spr'"):
        spr_region_figure(
            saved("prove", {}, {"spr_region_zeta": [0.1], "spr_region_omega": [1.0]}), tmp_path
        )
