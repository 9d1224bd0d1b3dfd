"""Lazy re-exports for package ``__init__`` modules: a name loads from its module on first use.

A package lists its public names in ``__all__`` and maps each to the module that defines it;
:func:`lazy_exports` returns the module-level ``__getattr__`` and ``__dir__`` (PEP 562) that import
that module only when the name is first read, so that ``import workbench.<package>`` loads none of
CasADi, cvxpy, python-flint or matplotlib and creates no import cycle::

    __all__ = ["Modes", "modal_analysis"]
    __getattr__, __dir__ = lazy_exports(__name__, {"Modes": "workbench.beam.modal", ...})
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Iterable, Mapping
from typing import Any

__all__ = ["lazy_exports"]


def lazy_exports(
    package: str, exports: Mapping[str, str], *, submodules: Iterable[str] = ()
) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """``__getattr__`` and ``__dir__`` for *package*, loading its public names on first use.

    Parameters
    ----------
    package
        The package's ``__name__``.
    exports
        Public name -> the absolute name of the module that defines it.
    submodules
        Names of sub-modules that are themselves the public API (imported on first use too).

    Returns
    -------
    tuple
        ``(__getattr__, __dir__)``, to assign at module level in the package's ``__init__``.
    """
    table = dict(exports)
    modules = frozenset(submodules)

    def __getattr__(name: str) -> Any:
        if name in modules:
            return importlib.import_module(f"{package}.{name}")
        module = table.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module), name)
        setattr(sys.modules[package], name, value)  # later reads skip __getattr__
        return value

    def __dir__() -> list[str]:
        return sorted({*vars(sys.modules[package]), *table, *modules})

    return __getattr__, __dir__
