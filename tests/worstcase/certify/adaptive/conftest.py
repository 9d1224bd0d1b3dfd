"""The attack signals both adaptive certificates' tests throw at a bound."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest


def _signals(problem: Any, best: np.ndarray, seed: int = 0) -> list[np.ndarray]:
    """Random bang-bang and uniform signals, perturbations of *best*, resonant sines/squares."""
    rng = np.random.default_rng(seed)
    n, dbar = problem.n_cells, problem.dbar
    out = [dbar * np.sign(rng.normal(size=n)) for _ in range(3)]
    out += [rng.uniform(-dbar, dbar, size=n) for _ in range(2)]
    for _ in range(3):
        flip = rng.random(n) < 0.05
        out.append(problem.project(np.where(flip, -best, best) + 0.1 * dbar * rng.normal(size=n)))
    t = problem.cell_times
    for omega in (8.6, 8.9, 9.2):  # the frozen loop's resonance is near 8.92 rad/s
        out.append(dbar * np.sin(omega * t))
        out.append(dbar * np.sign(np.sin(omega * t)))
    return out


@pytest.fixture(scope="session")
def attack_signals() -> Callable[..., list[np.ndarray]]:
    """:func:`_signals`, for tests (conftest is not importable under importlib mode)."""
    return _signals
