"""The windowed certificate of the adaptive loops (``method = "windowed_excursion"``).

:mod:`~workbench.worstcase.certify.adaptive.windowed.argument` (the argument, the windowed map
and the assumptions), :mod:`~workbench.worstcase.certify.adaptive.windowed.search` (the float
search, :func:`~workbench.worstcase.certify.adaptive.windowed.search.windowed_bound`: which
claims to search), :mod:`~workbench.worstcase.certify.adaptive.windowed.claim` (one claim: the
multipliers, storages and post-fixed point at one ``c``),
:mod:`~workbench.worstcase.certify.adaptive.windowed.floor` (a floor under every claim the
search can give, which decides what is not searched),
:mod:`~workbench.worstcase.certify.adaptive.windowed.continuation` (the search carried up from
a smaller dbar where a cold start diverges) and
:mod:`~workbench.worstcase.certify.adaptive.windowed.recheck` (the validated re-check).
"""

from typing import TYPE_CHECKING

from workbench._lazy import lazy_exports

__all__ = [
    "ASSUMPTIONS",
    "METHOD",
    "WindowFailed",
    "Windowed",
    "windowed_map",
    "windowed_bound",
    "recheck_windowed",
]

if TYPE_CHECKING:  # for type checkers and editors; at run time names load on first use
    from workbench.worstcase.certify.adaptive.windowed.argument import (
        ASSUMPTIONS,
        METHOD,
        Windowed,
        WindowFailed,
        windowed_map,
    )
    from workbench.worstcase.certify.adaptive.windowed.recheck import recheck_windowed
    from workbench.worstcase.certify.adaptive.windowed.search import windowed_bound

__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "ASSUMPTIONS": "workbench.worstcase.certify.adaptive.windowed.argument",
        "METHOD": "workbench.worstcase.certify.adaptive.windowed.argument",
        "WindowFailed": "workbench.worstcase.certify.adaptive.windowed.argument",
        "Windowed": "workbench.worstcase.certify.adaptive.windowed.argument",
        "windowed_map": "workbench.worstcase.certify.adaptive.windowed.argument",
        "windowed_bound": "workbench.worstcase.certify.adaptive.windowed.search",
        "recheck_windowed": "workbench.worstcase.certify.adaptive.windowed.recheck",
    },
)
