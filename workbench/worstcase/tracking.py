"""Bookkeeping shared by every search method: the simulation budget and the best signal so far."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from workbench.runtime.interrupts import deferred_interrupt


class Simulated(Protocol):
    """What a tracker needs of a problem (:class:`~workbench.worstcase.problem.WorstCaseProblem`
    is one): its number of cells, a simulation of a signal and that simulation's objective value.
    The problem module imports this one, never the other way round."""

    @property
    def n_cells(self) -> int: ...

    def simulate(self, d: np.ndarray) -> Any: ...

    def value(self, traj: Any) -> float: ...


class BudgetExhausted(Exception):
    """Raised inside a search when the simulation budget is used up."""


@dataclass
class Tracker:
    """Counts simulations and keeps the best signal seen; shared by every method.

    ``simulations`` counts forward simulations, including the one inside each gradient
    evaluation; ``gradients`` counts adjoint (reverse) sweeps.
    """

    problem: Simulated
    budget: int
    simulations: int = 0
    gradients: int = 0
    best_value: float = -math.inf
    best_d: np.ndarray | None = None
    history: list[float] = field(default_factory=list)
    t0: float = field(default_factory=time.perf_counter)
    progress: Any = None

    @property
    def remaining(self) -> int:
        return self.budget - self.simulations

    def offer(self, d: np.ndarray, value: float) -> None:
        """Record a signal whose objective value is already known."""
        if not math.isnan(value) and value > self.best_value:
            self.best_value, self.best_d = value, np.array(d, float).ravel().copy()
        self.history.append(value)
        if self.progress is not None:
            self.progress.step(f"best {self.best_value:.6g}", advance=0)

    def evaluate(self, d: np.ndarray) -> float:
        """Simulate *d* (one of the budget) and return its objective value."""
        if self.simulations >= self.budget:
            raise BudgetExhausted
        self.simulations += 1
        if self.progress is not None:
            self.progress.count = self.simulations
        with deferred_interrupt():  # a Ctrl-C inside CasADi would wreck the call
            value = self.problem.value(self.problem.simulate(d))
        self.offer(d, value)
        return value

    @property
    def wall_s(self) -> float:
        return time.perf_counter() - self.t0


@dataclass
class SearchOutcome:
    """What a method returns: the best signal (cell values) and how it was found."""

    method: str
    best_d: np.ndarray
    best_value: float
    simulations: int
    gradients: int
    wall_s: float
    interrupted: bool = False
    details: dict[str, Any] = field(default_factory=dict)
    history: list[float] = field(default_factory=list)

    @classmethod
    def from_tracker(
        cls, method: str, tracker: Tracker, *, interrupted: bool, details: dict[str, Any]
    ) -> SearchOutcome:
        """Collect a tracker's best signal (zeros if nothing was simulated) and its counters."""
        n = tracker.problem.n_cells
        best = tracker.best_d if tracker.best_d is not None else np.zeros(n)
        return cls(
            method=method,
            best_d=best,
            best_value=tracker.best_value if tracker.best_d is not None else float("nan"),
            simulations=tracker.simulations,
            gradients=tracker.gradients,
            wall_s=tracker.wall_s,
            interrupted=interrupted,
            details=details,
            history=list(tracker.history),
        )
