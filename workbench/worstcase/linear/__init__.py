"""Linear loops: the affine model of a loop and its analytic bounds.

:mod:`~workbench.worstcase.linear.affine` (the loop affine in the disturbance) and
:mod:`~workbench.worstcase.linear.bounds` (linearisation, l1 and H-infinity bounds of linear loops).
"""

from typing import TYPE_CHECKING

from workbench._lazy import lazy_exports

__all__ = [
    "AffineModel",
    "affine_model",
    "LinearLoop",
    "hinf_norm",
    "l1_continuous",
    "l1_grid",
    "linear_bounds",
    "linearise",
]

if TYPE_CHECKING:  # for type checkers and editors; at run time names load on first use
    from workbench.worstcase.linear.affine import AffineModel, affine_model
    from workbench.worstcase.linear.bounds import (
        LinearLoop,
        hinf_norm,
        l1_continuous,
        l1_grid,
        linear_bounds,
        linearise,
    )

__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "AffineModel": "workbench.worstcase.linear.affine",
        "affine_model": "workbench.worstcase.linear.affine",
        "LinearLoop": "workbench.worstcase.linear.bounds",
        "hinf_norm": "workbench.worstcase.linear.bounds",
        "l1_continuous": "workbench.worstcase.linear.bounds",
        "l1_grid": "workbench.worstcase.linear.bounds",
        "linear_bounds": "workbench.worstcase.linear.bounds",
        "linearise": "workbench.worstcase.linear.bounds",
    },
)
