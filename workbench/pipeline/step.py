"""One step of ``workbench run``: what it computes and how its function is found and called.

A :class:`Step` names its function by ``"module:function"`` candidates (the first importable
one is used, :func:`resolve`), so a run still plans a step whose module is not in the build;
:func:`call_step` calls it with the study and the arguments it accepts.
"""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from workbench.results.record import Result
from workbench.study.model import Study

__all__ = ["Step", "call_step", "resolve"]


@dataclass(frozen=True)
class Step:
    """One unit of work of a run.

    Attributes
    ----------
    name
        Folder name under ``results/`` and key in the manifest, e.g. ``simulate-fig2``.
    title
        Human-readable title for progress lines and the report.
    group
        Report section the step feeds: ``modes``, ``simulate``, ``prove``, ``worstcase``,
        ``export`` or ``sweep``.
    targets
        ``"module:function"`` candidates (or the functions themselves), the first importable
        one is called.
    study
        The study passed to the function (a calibrated variant for ``modes-calibrated``).
    args
        Further keyword arguments (JSON-able), e.g. ``{"scenario": "fig2"}``.
    out
        Folder passed as ``out=`` (the export's destination), or None.
    typical_s
        Typical seconds of a first (cold) computation, for ordering the first run; None for
        the group's (:data:`TYPICAL_S`). Later runs order by the last measured time.
    after
        Names of steps of the same run that this one starts after (those still to compute):
        they compute what it reads, e.g. the certificates that ``worstcase-bounds`` reads from
        the run's shared folder (:mod:`workbench.pipeline.shared`), so that it reads them
        instead of waiting for them in a worker while a core idles. Only the order depends on
        it: a step computes the same result whether they ran first or not.
    """

    name: str
    title: str
    group: str
    targets: tuple[str | Callable[..., Result], ...]
    study: Study
    args: dict[str, Any] = field(default_factory=dict)
    out: Path | None = None
    typical_s: float | None = None
    after: tuple[str, ...] = ()


def resolve(
    targets: tuple[str | Callable[..., Result], ...],
) -> tuple[Callable[..., Result] | None, str, str]:
    """The first importable ``module:function`` of *targets* (callables are taken as they are).

    Returns
    -------
    (function or None, target, reason)
        *target* names the function (``module:qualname``); *reason* says why no candidate was
        usable (empty when one was).
    """
    reasons = []
    for target in targets:
        if callable(target):
            return target, f"{target.__module__}:{target.__qualname__}", ""
        module_name, func_name = target.split(":")
        try:
            module = importlib.import_module(module_name)
        except ImportError as exc:  # not landed yet, or needs a part that has not
            reasons.append(f"{module_name}: {exc}")
            continue
        func = getattr(module, func_name, None)
        if callable(func):
            return func, target, ""
        reasons.append(f"{module_name} has no {func_name}()")
    first = targets[0] if targets else "nothing"
    return None, first if isinstance(first, str) else repr(first), "; ".join(reasons)


def call_step(func: Callable[..., Result], step: Step) -> Result:
    """Call *func* with the study and the step's arguments it accepts (keyword-only API)."""
    offered: dict[str, Any] = {"study": step.study, **step.args}
    if step.out is not None:
        offered["out"] = step.out
    params = inspect.signature(func).parameters
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values()):
        kwargs = offered
    else:
        kwargs = {k: v for k, v in offered.items() if k in params}
    result = func(**kwargs)
    if not isinstance(result, Result):
        raise TypeError(f"{step.name} returned {type(result).__name__}, expected a Result")
    return result
