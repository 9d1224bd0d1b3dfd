"""Certified re-tuning of the controller: an outer search over inner certificates.

:mod:`~workbench.design.space` (the parameters and how they map onto a study),
:mod:`~workbench.design.margin` (the strict KYP margin LMI, proven over the rationals),
:mod:`~workbench.design.bound` (the certified worst-case bound, from the certification dispatcher),
:mod:`~workbench.design.evaluate` (one candidate), :mod:`~workbench.design.search` (differential
evolution), :mod:`~workbench.design.robust` (the uncertainty box),
:mod:`~workbench.design.studyfile` (writing the redesigned study) and
:mod:`~workbench.design.retune` (``workbench design``).
"""

from typing import TYPE_CHECKING

from workbench._lazy import lazy_exports

__all__ = [
    "design",
    "check_margin_reachable",
    "apply",
    "overrides",
    "KypMargin",
    "kyp_margin",
    "design_margin",
    "certified_bound",
    "box_certificate",
    "robustness",
    "pareto_layers",
    "load_redesign",
    "redesign_text",
    "dump_toml",
]

if TYPE_CHECKING:  # for type checkers and editors; at run time names load on first use
    from workbench.design.bound import box_certificate, certified_bound
    from workbench.design.margin import KypMargin, design_margin, kyp_margin
    from workbench.design.redesign import load_redesign
    from workbench.design.retune import check_margin_reachable, design
    from workbench.design.robust import robustness
    from workbench.design.search import pareto_layers
    from workbench.design.space import apply, overrides
    from workbench.design.studyfile import dump_toml, redesign_text

__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "design": "workbench.design.retune",
        "check_margin_reachable": "workbench.design.retune",
        "apply": "workbench.design.space",
        "overrides": "workbench.design.space",
        "KypMargin": "workbench.design.margin",
        "kyp_margin": "workbench.design.margin",
        "design_margin": "workbench.design.margin",
        "certified_bound": "workbench.design.bound",
        "box_certificate": "workbench.design.bound",
        "robustness": "workbench.design.robust",
        "pareto_layers": "workbench.design.search",
        "load_redesign": "workbench.design.redesign",
        "redesign_text": "workbench.design.studyfile",
        "dump_toml": "workbench.design.studyfile",
    },
)
