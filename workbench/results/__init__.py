"""Results: what a computation returns, saved as JSON + NPZ, and the store of a run's results.

:mod:`~workbench.results.record` (:class:`~workbench.results.record.Result`, with the study hash,
package versions and git commit), :mod:`~workbench.results.outputs` (which folders a command may
write or replace, and atomic writes) and
:mod:`~workbench.results.store` (the report folder of a run, its manifest, the code version and
cache keys that decide whether a saved result can be reused).
"""

from typing import TYPE_CHECKING

from workbench._lazy import lazy_exports

__all__ = [
    "Result",
    "provenance",
    "versions",
    "write_folder",
    "to_jsonable",
    "ReportPaths",
    "CorruptResult",
    "cache_key",
    "code_version",
    "load_verified",
    "source_files",
]

if TYPE_CHECKING:  # for type checkers and editors; at run time names load on first use
    from workbench.results.outputs import write_folder
    from workbench.results.record import Result, provenance, to_jsonable, versions
    from workbench.results.store import (
        CorruptResult,
        ReportPaths,
        cache_key,
        code_version,
        load_verified,
        source_files,
    )

__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "Result": "workbench.results.record",
        "provenance": "workbench.results.record",
        "versions": "workbench.results.record",
        "write_folder": "workbench.results.outputs",
        "to_jsonable": "workbench.results.record",
        "ReportPaths": "workbench.results.store",
        "CorruptResult": "workbench.results.store",
        "cache_key": "workbench.results.store",
        "code_version": "workbench.results.store",
        "load_verified": "workbench.results.store",
        "source_files": "workbench.results.store",
    },
)
