"""The least fixed point of a monotone bound map, by iteration from zero (Kleene iteration).

Both small-gain arguments close the same way: a monotone map ``F`` takes assumed bounds to
derived ones, and its least fixed point, reached by iterating from zero, is the candidate the
certificate inflates and re-checks. The ``fixed_smc`` small gain iterates the scalar
``S -> dbar N_sd + rho(S) N_sr``
(:func:`workbench.worstcase.certify.fixed_smc.small_gain.fixed_point`), the adaptive excursion
map the vector ``(delta, S, Psi[, Q])``
(:func:`workbench.worstcase.certify.adaptive.excursion.fixed_point`). The iteration is in
floating point and proves nothing: it only proposes the point.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

__all__ = ["Iteration", "least_fixed_point"]


@dataclass(frozen=True, eq=False)
class Iteration:
    """The outcome of :func:`least_fixed_point`.

    Attributes
    ----------
    point : object or None
        The fixed point reached, or None when the iteration escaped or hit its cap.
    steps : int
        Applications of the map made.
    escaped : bool
        True when an image left the bounded region (the map has no fixed point there).
    last : object
        The last image computed (the escaping one, the fixed point, or the last iterate).
    info : object
        What the map returned beside the image at its last application (None at the cap).
    """

    point: Any
    steps: int
    escaped: bool
    last: Any
    info: Any = None


def least_fixed_point(
    step: Callable[[Any], tuple[Any, Any]],
    start: Any,
    *,
    limit: int,
    escaped: Callable[[Any], bool],
    converged: Callable[[Any, Any], bool],
) -> Iteration:
    """Iterate ``x -> step(x)[0]`` from *start* until ``converged(new, x)`` or ``escaped(new)``.

    *step* returns ``(image, info)``; at most *limit* applications are made.
    """
    x = start
    for it in range(limit):
        new, info = step(x)
        if escaped(new):
            return Iteration(None, it + 1, True, new, info)
        if converged(new, x):
            return Iteration(new, it + 1, False, new, info)
        x = new
    return Iteration(None, limit, False, x)
