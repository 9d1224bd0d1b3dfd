"""The record every certified worst-case bound is returned as.

A :class:`BoundCertificate` brackets a worst case from above: ``bound`` is an upper bound on the
objective (``sup_{t<=T} |y(t)|`` for ``peak``, ``|y(T)|`` for ``final``, a norm of the parameter
drift for ``drift``) over *every* measurable disturbance ``|d(t)| <= dbar``, not only over the
signals a search tries. ``certified`` is true only after the number has been re-checked by an
independent computation in exact or validated (ball) arithmetic; a floating-point solver status
is never enough. When no sound argument applies, ``bound`` is ``None`` and ``reason`` says why.

``candidates`` holds the value each method produced (``None`` where it gave none), so the report
can show how the methods compare; ``bound`` is the tightest certified one. ``arrays`` holds the
certificate's data (Lyapunov matrices, multipliers, fixed-point iterates, Gram matrices) for
``arrays.npz``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass(frozen=True, eq=False)
class BoundCertificate:
    """An upper bound on a worst case, with the argument behind it.

    Attributes
    ----------
    bound : float or None
        The certified upper bound, or ``None`` when no sound bound could be given.
    certified : bool
        True only when ``bound`` was re-checked in exact or validated arithmetic.
    method : str
        Name of the method whose value is ``bound`` (or that was tried, when ``bound`` is None).
    assumptions : tuple of str
        What the argument relies on, in words (e.g. ``"d measurable, |d(t)| <= dbar"``).
    reason : str or None
        Why there is no bound (only when ``bound`` is None).
    candidates : dict
        Method name -> value it gave (None where it gave none).
    arrays : dict
        Named numpy arrays of the certificate's data, saved beside the result.
    details : dict
        JSON-able extra information (iterations, multipliers as lists, timings).
    """

    bound: float | None
    certified: bool
    method: str
    assumptions: tuple[str, ...] = ()
    reason: str | None = None
    candidates: dict[str, float | None] = field(default_factory=dict)
    arrays: dict[str, np.ndarray] = field(default_factory=dict)
    details: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.bound is None and self.certified:
            raise ValueError("a certificate without a bound cannot be certified")
        if self.bound is None and not self.reason:
            raise ValueError("a missing bound needs a reason")

    @classmethod
    def none(
        cls, method: str, reason: str, *, candidates: dict[str, float | None] | None = None
    ) -> BoundCertificate:
        """No sound bound: ``bound = None`` with *reason*."""
        return cls(
            bound=None, certified=False, method=method, reason=reason, candidates=candidates or {}
        )

    def to_dict(self) -> dict[str, Any]:
        """The ``bound_details`` document of ``worstcase --json`` (arrays left out)."""
        return {
            "certified": self.certified,
            "method": self.method,
            "assumptions": list(self.assumptions),
            "reason": self.reason,
            "candidates": dict(self.candidates),
            **self.details,
        }
