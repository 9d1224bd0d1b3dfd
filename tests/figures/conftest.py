"""Shared by the figure tests: saved-result-shaped inputs, and figures caught as they are drawn."""

from __future__ import annotations

from types import ModuleType
from typing import Any

import numpy as np
import pytest
from matplotlib.figure import Figure

from workbench.results.record import Result


@pytest.fixture
def saved() -> Any:
    """``saved(kind, data, arrays)``: a result as a figure reads it back from disk."""
    return _saved


def _saved(kind: str, data: dict[str, Any], arrays: dict[str, Any] | None = None) -> Result:
    """A result as a figure reads it back from disk: JSON-shaped data, numpy arrays."""
    return Result(
        kind=kind, data=data, arrays={k: np.asarray(v) for k, v in (arrays or {}).items()}
    )


@pytest.fixture
def plain() -> Any:
    """``plain(fig)`` asserts *fig* is a bare Figure, drawn without pyplot."""
    return _plain


def _plain(fig: Figure) -> None:
    """A figure built on :class:`~matplotlib.figure.Figure` directly: no pyplot window manager."""
    assert isinstance(fig, Figure)
    assert fig.canvas.manager is None


@pytest.fixture
def caught(monkeypatch: pytest.MonkeyPatch) -> Any:
    """``caught(module)`` -> the list the figures *module* builds are appended to."""

    def catch(module: ModuleType) -> list[Figure]:
        figures: list[Figure] = []

        class Caught(Figure):
            def __init__(self, *args: Any, **kwargs: Any) -> None:
                super().__init__(*args, **kwargs)
                figures.append(self)

        monkeypatch.setattr(module, "Figure", Caught)
        return figures

    return catch


@pytest.fixture
def lines() -> Any:
    """``lines(ax)`` -> the (x, y) data of every line on *ax*, as arrays, in drawing order."""

    def of(ax: Any) -> list[tuple[np.ndarray, np.ndarray]]:
        return [(np.asarray(ln.get_xdata()), np.asarray(ln.get_ydata())) for ln in ax.get_lines()]

    return of
