"""``workbench bench``: each benchmark measures the workbench and its peer in the same run.

A benchmark is a function returning at least ``{"workbench_s", "peer", "peer_s", "ratio"}``
(``ratio`` = peer_s / workbench_s, so larger is better for the workbench), plus whatever else it
checked (e.g. the maximum deviation between the two answers). Registered by name in
:data:`BENCHMARKS` as ``"module:function"`` so that importing this module stays cheap.

A benchmark whose function takes a ``study`` keyword runs on the study it is given (``workbench
bench --study FILE``; by default its own, the paper study): the certified region, coverage and
user plants measured on a variant of the study (:func:`takes_study`). The others measure the
workbench's speed on the paper study against fixed budgets and take none.
"""

from __future__ import annotations

import importlib
import inspect
import time
from typing import TYPE_CHECKING, Any

from workbench.errors import ParameterError
from workbench.results.record import Result
from workbench.runtime.progress import Progress

if TYPE_CHECKING:
    from workbench.study.model import Study

BENCHMARKS: dict[str, str] = {
    "modal_1000_elements": "workbench.bench.beam:modal_1000_elements",
    "modes_command_1000": "workbench.bench.beam:modes_command_1000",
    "closed_loop_40s": "workbench.bench.sim:closed_loop_40s",
    "monte_carlo_1000": "workbench.bench.sim:monte_carlo_1000",
    "simulator_reuse": "workbench.bench.sim:simulator_reuse",
    "worstcase_linear": "workbench.bench.worstcase:worstcase_linear",
    "falsification_peer": "workbench.bench.worstcase:falsification_peer",
    "certified_bounds": "workbench.bench.certified:certified_bounds",
    "certified_coverage": "workbench.bench.coverage:certified_coverage",
    "certified_region": "workbench.bench.region:certified_region",
    "certified_plants": "workbench.bench.plants:certified_plants",
    "validated_l1": "workbench.bench.worstcase:validated_l1",
    "prove": "workbench.bench.verify:prove_speed",
    "run_end_to_end": "workbench.bench.run:bench_run_end_to_end",
    "design": "workbench.bench.design:design_default",
    "adaptive_certificates": "workbench.bench.adaptive:adaptive_certificates",
    "solver_threads": "workbench.bench.threads:solver_threads",
}


def _function(name: str) -> Any:
    if name not in BENCHMARKS:
        raise ParameterError(
            f"only must be one of {', '.join(BENCHMARKS)}, got {name!r}", parameter="only"
        )
    module, func = BENCHMARKS[name].split(":")
    return getattr(importlib.import_module(module), func)


def takes_study(name: str) -> bool:
    """Whether benchmark *name* runs on a study it is given (its function has a ``study``
    keyword)."""
    return "study" in inspect.signature(_function(name)).parameters


def run_benchmark(name: str, study: Study | None = None) -> dict[str, Any]:
    """Benchmark *name*, on *study* when given (only for a benchmark that :func:`takes_study`)."""
    func = _function(name)
    t0 = time.perf_counter()
    out: dict[str, Any] = func() if study is None else func(study=study)
    out.setdefault("total_s", time.perf_counter() - t0)
    return out


def run_benchmarks(*, only: list[str] | None = None, study: Study | None = None) -> Result:
    """Run the benchmarks named in *only* (default: all), in that order; kind ``bench``.

    With *study*, each of them runs on it, and each must take one (:func:`takes_study`; by
    default those that do); the document names the study (``study``: name and hash).
    """
    for name in only or ():
        _function(name)  # an unknown name is refused before anything runs
    if study is None:
        names = only or list(BENCHMARKS)
    else:
        taking = [name for name in BENCHMARKS if takes_study(name)]
        names = only or taking
        fixed = [name for name in names if name not in taking]
        if fixed:
            raise ParameterError(
                f"--study is taken by the benchmarks {', '.join(taking)}; {', '.join(fixed)} "
                "run on the paper study only",
                parameter="study",
            )
    results: dict[str, Any] = {}
    with Progress("bench", total=len(names)) as progress:
        for name in names:
            progress.step(f"{name} ...", advance=0, force=True)
            results[name] = run_benchmark(name, study)
            progress.step(name, force=True)
    data: dict[str, Any] = {"benchmarks": results}
    if study is not None:
        data["study"] = {"name": study.name, "hash": study.hash}
    if "certified_coverage" in results:  # the design-space coverage, also at the top (DESIGN.md)
        cov = results["certified_coverage"]
        data["certified_coverage"] = {
            key: cov[key]
            for key in (
                "designs",
                "certified_fraction",
                "found_over_bound",
                "seconds_per_certificate",
            )
        }
    return Result.create("bench", data)
