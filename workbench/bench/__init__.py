"""The benchmarks of ``workbench bench``, one module per area, each against its peer.

:mod:`~workbench.bench.registry` (the table of benchmarks, running one, the command),
:mod:`~workbench.bench.beam` (a 1000-element modal analysis and ``workbench modes``),
:mod:`~workbench.bench.sim` (the 40 s closed loop against python-control, the 1000-run Monte Carlo,
simulator reuse), :mod:`~workbench.bench.verify` (``workbench prove``),
:mod:`~workbench.bench.worstcase` (the search on linear loops against their l1 bound, the
falsification peer, the validated l1 norm), :mod:`~workbench.bench.certified` (certified bounds and
their coverage) and :mod:`~workbench.bench.design` (``workbench design``).
"""

from typing import TYPE_CHECKING

from workbench._lazy import lazy_exports

__all__ = [
    "BENCHMARKS",
    "run_benchmark",
    "modal_1000_elements",
    "modes_command_1000",
    "closed_loop_40s",
    "monte_carlo_1000",
    "simulator_reuse",
    "prove_speed",
    "worstcase_linear",
    "falsification_peer",
    "validated_l1",
    "certified_bounds",
    "design_default",
]

if TYPE_CHECKING:  # for type checkers and editors; at run time names load on first use
    from workbench.bench.beam import modal_1000_elements, modes_command_1000
    from workbench.bench.certified import certified_bounds
    from workbench.bench.design import design_default
    from workbench.bench.registry import BENCHMARKS, run_benchmark
    from workbench.bench.sim import closed_loop_40s, monte_carlo_1000, simulator_reuse
    from workbench.bench.verify import prove_speed
    from workbench.bench.worstcase import falsification_peer, validated_l1, worstcase_linear

__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "BENCHMARKS": "workbench.bench.registry",
        "run_benchmark": "workbench.bench.registry",
        "modal_1000_elements": "workbench.bench.beam",
        "modes_command_1000": "workbench.bench.beam",
        "closed_loop_40s": "workbench.bench.sim",
        "monte_carlo_1000": "workbench.bench.sim",
        "simulator_reuse": "workbench.bench.sim",
        "prove_speed": "workbench.bench.verify",
        "worstcase_linear": "workbench.bench.worstcase",
        "falsification_peer": "workbench.bench.worstcase",
        "validated_l1": "workbench.bench.worstcase",
        "certified_bounds": "workbench.bench.certified",
        "design_default": "workbench.bench.design",
    },
)
