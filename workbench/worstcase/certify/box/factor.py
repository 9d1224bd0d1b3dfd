"""The loop-transformation factor ``c`` that every cell of the box cover is certified at.

``mrac_smc`` moves the compensator's linear part ``c eta a s`` into the linear system (see
:mod:`workbench.worstcase.certify.adaptive.model`); each sub-box's certificate holds at any
``c``, and the box's bound is its worst leaf's. :func:`box_factor` chooses ``c`` by the floor of
:mod:`workbench.worstcase.certify.adaptive.windowed.floor` (the windowed bound with the
adaptation's terms left out, from the chunk norms alone) on the plants at the box's corners and
centre: the ``c`` whose largest floor over them is lowest
(:func:`~workbench.worstcase.certify.adaptive.windowed.floor.lowest_floor`). Measured on the
paper's redesign (+-20 % box, budget 64): ``c = 0.96`` (largest floor 0.010305 against
0.010553 at 1), and the box bound is 0.0122 against 0.0126956 at ``c = 1`` (c = 0.94:
0.012174, 0.97: 0.012295, 0.9: 0.013105, 0.85: 0.015020). The choice is a heuristic of the
search: each leaf is re-checked at it like at any other ``c``. The floor does not say whether
the cells close (with a budget of 128, 64 first cells over the whole damping range, half do
not at 0.96); :func:`~workbench.worstcase.certify.box.branch_and_bound.box_bound` then covers
the box at :data:`DEFAULT_C` instead.
"""

from __future__ import annotations

import itertools
from typing import Any

from workbench.worstcase.certify.box.cells import AXES, SubBox
from workbench.worstcase.certify.box.subbox import _centre_problem

__all__ = ["DEFAULT_C", "FLOOR_WINDOWS", "box_factor"]

#: The factor where the loop has no compensator or every floor is unbounded.
DEFAULT_C = 1.0
#: Windows of the floors (the windowed certificate's first count).
FLOOR_WINDOWS = 8


def box_plants(box: SubBox) -> list[SubBox]:
    """The box's centre and its corners, each as a box of zero width (lo == hi), once each."""
    ranges = box.ranges()
    centre = SubBox.of({a: (v, v) for a, v in box.centre().items()})
    corners = [
        SubBox(*((v, v) for v in values))
        for values in itertools.product(*(sorted({lo, hi}) for lo, hi in ranges.values()))
    ]
    return list(dict.fromkeys([centre, *corners]))  # a zero-width axis repeats corners


def box_factor(study: Any, box: SubBox, controller: str) -> dict[str, Any]:
    """``{"c", "largest_floor", "plants", "chosen_by"}``: the factor of *box*'s cells.

    ``largest_floor`` is None where *controller* has no compensator or every floor is
    unbounded; ``c`` is then :data:`DEFAULT_C`.
    """
    from workbench.worstcase.certify.adaptive.windowed.floor import lowest_floor

    plants = box_plants(box)
    none = {
        "c": DEFAULT_C,
        "largest_floor": None,
        "plants": 0,
        "chosen_by": "no compensator: c does not enter the loop",
    }
    if controller != "mrac_smc":
        return none
    problems = [_centre_problem(study, b, controller)[0] for b in plants]
    smc = problems[0].loop.setup["controller"]["smc"]
    if not smc["enabled"] or not float(smc["eta"]) > 0:
        return none
    got = lowest_floor(problems, FLOOR_WINDOWS)
    if got is None:
        return {**none, "plants": len(plants), "chosen_by": "every floor unbounded: the default"}
    return {
        "c": got[0],
        "largest_floor": got[1],
        "plants": len(plants),
        "chosen_by": (
            f"the lowest largest floor ({FLOOR_WINDOWS} windows) over the box's centre and "
            f"corners ({', '.join(AXES)})"
        ),
    }
