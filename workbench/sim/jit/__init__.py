"""Compiled C loops of a CasADi step, cached by the expression's hash.

:mod:`~workbench.sim.jit.compile` (the compiler, the cache folder and its size cap),
:mod:`~workbench.sim.jit.scan` (one run's compiled loop), :mod:`~workbench.sim.jit.lanes`
(several runs side by side in one compiled loop) and
:mod:`~workbench.sim.jit.index` (compiled simulators found by what they are built from, without
building them again).
"""

from typing import TYPE_CHECKING

from workbench._lazy import lazy_exports

__all__ = [
    "cache_dir",
    "compiled",
    "compiled_scan",
    "prune",
    "compiled_scan_lanes",
    "compiled_known",
]

if TYPE_CHECKING:  # for type checkers and editors; at run time names load on first use
    from workbench.sim.jit.compile import cache_dir, compiled, prune
    from workbench.sim.jit.index import compiled_known
    from workbench.sim.jit.lanes import compiled_scan_lanes
    from workbench.sim.jit.scan import compiled_scan

__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "cache_dir": "workbench.sim.jit.compile",
        "compiled": "workbench.sim.jit.compile",
        "compiled_scan": "workbench.sim.jit.scan",
        "prune": "workbench.sim.jit.compile",
        "compiled_scan_lanes": "workbench.sim.jit.lanes",
        "compiled_known": "workbench.sim.jit.index",
    },
)
