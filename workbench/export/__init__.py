"""Export of the symbolic models: CasADi Functions and matrices, the files written, their README.

:mod:`~workbench.export.symbolic` (the closed loop's Functions, chained simulation blocks and the
matrices of the linear loops), :mod:`~workbench.export.write` (``workbench export``: the formats,
the files written and what was not exported) and :mod:`~workbench.export.readme` (the README and
manifest of the export folder).
"""

from typing import TYPE_CHECKING

from workbench._lazy import lazy_exports

__all__ = [
    "FORMATS",
    "export_models",
    "not_exported",
    "closed_loop",
    "export_functions",
    "export_matrices",
    "simulate_chained",
    "MANIFEST",
]

if TYPE_CHECKING:  # for type checkers and editors; at run time names load on first use
    from workbench.export.readme import MANIFEST
    from workbench.export.symbolic import (
        closed_loop,
        export_functions,
        export_matrices,
        simulate_chained,
    )
    from workbench.export.write import FORMATS, export_models, not_exported

__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "FORMATS": "workbench.export.write",
        "export_models": "workbench.export.write",
        "not_exported": "workbench.export.write",
        "closed_loop": "workbench.export.symbolic",
        "export_functions": "workbench.export.symbolic",
        "export_matrices": "workbench.export.symbolic",
        "simulate_chained": "workbench.export.symbolic",
        "MANIFEST": "workbench.export.readme",
    },
)
