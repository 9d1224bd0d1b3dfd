"""The mode-shape figure, drawn from a saved ``modes`` result alone."""

from __future__ import annotations

from typing import Any

import numpy as np

from workbench.figures.modes import mode_shapes_figure


def test_one_panel_per_mode_with_both_shapes_scaled_to_a_unit_tip(
    saved: Any, plain: Any, lines: Any
) -> None:
    x = np.linspace(0.0, 0.6, 7)
    bare = np.column_stack([x**2, np.sin(5 * x), -(x**3)])  # the third with a negative tip
    patched = 2.0 * bare + 0.01
    result = saved(
        "modes",
        {
            "elements": 6,
            "parameters": "as given",
            "bare": {"hz": [1.5, 9.5, 26.6]},
            "with_patches": {"hz": [1.6, 9.9, 27.9]},
            "patches": {"actuator": {"start": 0.1, "length": 0.05}},
        },
        {"x": x, "bare_shapes": bare, "with_patches_shapes": patched},
    )
    fig = mode_shapes_figure(result)
    plain(fig)
    assert len(fig.axes) == 3
    for i, ax in enumerate(fig.axes):
        (xb, yb), (xp, yp) = lines(ax)[:2]
        assert np.array_equal(xb, x) and np.array_equal(xp, x)
        assert np.array_equal(yb, bare[:, i] / bare[-1, i])
        assert np.array_equal(yp, patched[:, i] / patched[-1, i])
        assert ax.get_ylabel() == f"mode {i + 1}"
        labels = [t.get_text() for t in ax.get_legend().get_texts()]
        assert labels == [
            f"bare, {result.data['bare']['hz'][i]:.3f} Hz",
            f"with patches, {result.data['with_patches']['hz'][i]:.3f} Hz",
        ]
    assert fig.axes[-1].get_xlabel() == "x (m) from the clamp; shaded: patches"
    assert fig.get_suptitle() == "Mode shapes, 6 elements, parameters as given"
