"""MRAC with smooth sliding-mode compensation (paper Sections III-IV) as CasADi expressions.

:mod:`~workbench.control.mrac` (the input and output filters, the reference model and the adaptive
law), :mod:`~workbench.control.matching` (the matching parameters theta* of eqs 14-21 and the error
model of eqs 22-24), :mod:`~workbench.control.smc` (the sliding surface and the compensator
``-eta*tanh(a*s)``) and :mod:`~workbench.control.loop` (plant, filters, adaptive law, compensator
and reference model in one CasADi ODE, :class:`~workbench.control.loop.ClosedLoop`).
"""

from typing import TYPE_CHECKING

from workbench._lazy import lazy_exports

__all__ = [
    "CONTROLLERS",
    "ADAPTIVE_CONTROLLERS",
    "SMC_CONTROLLERS",
    "ClosedLoop",
    "build_closed_loop",
    "ErrorModel",
    "theta_star",
    "error_model",
    "filter_realization",
    "reference_realization",
    "sign_rho",
    "mrac_law",
    "sliding_surface",
    "smc_control",
    "filtered_derivative",
]

if TYPE_CHECKING:  # for type checkers and editors; at run time names load on first use
    from workbench.control.loop import (
        ADAPTIVE_CONTROLLERS,
        CONTROLLERS,
        SMC_CONTROLLERS,
        ClosedLoop,
        build_closed_loop,
    )
    from workbench.control.matching import ErrorModel, error_model, theta_star
    from workbench.control.mrac import filter_realization, mrac_law, reference_realization, sign_rho
    from workbench.control.smc import filtered_derivative, sliding_surface, smc_control

__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "CONTROLLERS": "workbench.control.loop",
        "ADAPTIVE_CONTROLLERS": "workbench.control.loop",
        "SMC_CONTROLLERS": "workbench.control.loop",
        "ClosedLoop": "workbench.control.loop",
        "build_closed_loop": "workbench.control.loop",
        "ErrorModel": "workbench.control.matching",
        "theta_star": "workbench.control.matching",
        "error_model": "workbench.control.matching",
        "filter_realization": "workbench.control.mrac",
        "reference_realization": "workbench.control.mrac",
        "sign_rho": "workbench.control.mrac",
        "mrac_law": "workbench.control.mrac",
        "sliding_surface": "workbench.control.smc",
        "smc_control": "workbench.control.smc",
        "filtered_derivative": "workbench.control.smc",
    },
)
