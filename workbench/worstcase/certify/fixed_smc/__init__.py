"""Certified bounds of the fixed controller with the SMC compensator.

:mod:`~workbench.worstcase.certify.fixed_smc.small_gain` (a sector bound on the compensator and a
small-gain fixed point over the l1 norms of the loop's channels) and
:mod:`~workbench.worstcase.certify.fixed_smc.star_norm` (the star-norm LMI, re-checked).
"""

from typing import TYPE_CHECKING

from workbench._lazy import lazy_exports

__all__ = [
    "certify_small_gain",
    "recheck_small_gain",
    "certify_lmi",
    "recheck_lmi",
]

if TYPE_CHECKING:  # for type checkers and editors; at run time names load on first use
    from workbench.worstcase.certify.fixed_smc.small_gain import (
        certify_small_gain,
        recheck_small_gain,
    )
    from workbench.worstcase.certify.fixed_smc.star_norm import certify_lmi, recheck_lmi

__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "certify_small_gain": "workbench.worstcase.certify.fixed_smc.small_gain",
        "recheck_small_gain": "workbench.worstcase.certify.fixed_smc.small_gain",
        "certify_lmi": "workbench.worstcase.certify.fixed_smc.star_norm",
        "recheck_lmi": "workbench.worstcase.certify.fixed_smc.star_norm",
    },
)
