"""Certified bounds over an uncertainty box of plants.

:mod:`~workbench.worstcase.certify.box.cells` (the cells of a cover,
:class:`~workbench.worstcase.certify.box.cells.SubBox`, and the exact check that they tile a box),
:mod:`~workbench.worstcase.certify.box.subbox` (one sub-box certified),
:mod:`~workbench.worstcase.certify.box.branch_and_bound` (the box split until every piece is
certified, :func:`~workbench.worstcase.certify.box.branch_and_bound.box_bound`) and
:mod:`~workbench.worstcase.certify.box.tighten` (the worst leaves split further once the box is
covered).
"""

from typing import TYPE_CHECKING

from workbench._lazy import lazy_exports

__all__ = [
    "SubBox",
    "certify_sub_box",
    "MAX_BOXES",
    "box_bound",
    "tighten_worst",
]

if TYPE_CHECKING:  # for type checkers and editors; at run time names load on first use
    from workbench.worstcase.certify.box.branch_and_bound import MAX_BOXES, box_bound
    from workbench.worstcase.certify.box.cells import SubBox
    from workbench.worstcase.certify.box.subbox import certify_sub_box
    from workbench.worstcase.certify.box.tighten import tighten_worst

__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "SubBox": "workbench.worstcase.certify.box.cells",
        "certify_sub_box": "workbench.worstcase.certify.box.subbox",
        "MAX_BOXES": "workbench.worstcase.certify.box.branch_and_bound",
        "box_bound": "workbench.worstcase.certify.box.branch_and_bound",
        "tighten_worst": "workbench.worstcase.certify.box.tighten",
    },
)
