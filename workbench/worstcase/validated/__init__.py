"""Validated arithmetic: ball-arithmetic l1 norms, enclosures and the float side.

:mod:`~workbench.worstcase.validated.l1` (the validated l1 upper bound of a channel,
:class:`~workbench.worstcase.validated.l1.L1Bound`), :mod:`~workbench.worstcase.validated.chunks`
(the same over the windows of the horizon), :mod:`~workbench.worstcase.validated.enclosures`
(ball enclosures of flows and responses, directed rounding),
:mod:`~workbench.worstcase.validated.modal` (the same from a ball diagonalisation) and
:mod:`~workbench.worstcase.validated.float_side` (the float side: structural reduction,
balancing, crossings, the float l1 integral).
"""

from typing import TYPE_CHECKING

from workbench._lazy import lazy_exports

__all__ = [
    "L1Bound",
    "l1_upper",
    "l1_upper_channels",
    "PRECISION",
    "float_down",
    "float_up",
    "balance",
    "float_crossings",
    "l1_float",
    "reduce_structurally",
]

if TYPE_CHECKING:  # for type checkers and editors; at run time names load on first use
    from workbench.worstcase.validated.enclosures import PRECISION, float_down, float_up
    from workbench.worstcase.validated.float_side import (
        balance,
        float_crossings,
        l1_float,
        reduce_structurally,
    )
    from workbench.worstcase.validated.l1 import L1Bound, l1_upper, l1_upper_channels

__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "L1Bound": "workbench.worstcase.validated.l1",
        "l1_upper": "workbench.worstcase.validated.l1",
        "l1_upper_channels": "workbench.worstcase.validated.l1",
        "PRECISION": "workbench.worstcase.validated.enclosures",
        "float_down": "workbench.worstcase.validated.enclosures",
        "float_up": "workbench.worstcase.validated.enclosures",
        "balance": "workbench.worstcase.validated.float_side",
        "float_crossings": "workbench.worstcase.validated.float_side",
        "l1_float": "workbench.worstcase.validated.float_side",
        "reduce_structurally": "workbench.worstcase.validated.float_side",
    },
)
