"""The cells of a box cover: boxes of plant scale factors as exact rationals, how one is halved
and the exact check that leaves tile a box.

:class:`SubBox` is a box of ``(omega_scale, zeta_scale, kp_scale)``; :func:`split_axis` picks the
axis to halve and :func:`refine` halves every box once; :func:`tiles` proves that leaves cover a
box. :mod:`~workbench.worstcase.certify.box.subbox` certifies one cell,
:mod:`~workbench.worstcase.certify.box.branch_and_bound` covers a box with them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

__all__ = ["AXES", "SPLIT_WEIGHT", "SubBox", "refine", "split_axis", "tiles"]

AXES = ("omega_scale", "zeta_scale", "kp_scale")


@dataclass(frozen=True)
class SubBox:
    """A box of scale factors, as exact rationals (``lo <= hi`` on every axis)."""

    omega_scale: tuple[Fraction, Fraction]
    zeta_scale: tuple[Fraction, Fraction]
    kp_scale: tuple[Fraction, Fraction]

    @classmethod
    def of(cls, ranges: dict[str, Any]) -> SubBox:
        """From ``{axis: (lo, hi)}`` floats (taken exactly)."""
        return cls(*(tuple(Fraction(float(v)) for v in ranges[a]) for a in AXES))  # type: ignore[arg-type]

    def ranges(self) -> dict[str, tuple[Fraction, Fraction]]:
        return {a: getattr(self, a) for a in AXES}

    def centre(self) -> dict[str, float]:
        """The centre as floats (the centre plant is built from these exact floats)."""
        return {a: float((lo + hi) / 2) for a, (lo, hi) in self.ranges().items()}

    def volume(self, axes: Sequence[str] = AXES) -> Fraction:
        """The volume over *axes* (by default all of them)."""
        out = Fraction(1)
        for a in axes:
            lo, hi = getattr(self, a)
            out *= hi - lo
        return out

    def split(self, axis: str) -> tuple[SubBox, SubBox]:
        """The two halves along *axis* (they share the mid plane; together they cover self)."""
        lo, hi = getattr(self, axis)
        mid = Fraction(float((lo + hi) / 2))  # a float-exact cut keeps the centres simple
        left = {**self.ranges(), axis: (lo, mid)}
        right = {**self.ranges(), axis: (mid, hi)}
        return SubBox(**left), SubBox(**right)

    def to_dict(self) -> dict[str, list[float]]:
        return {a: [float(lo), float(hi)] for a, (lo, hi) in self.ranges().items()}


def refine(boxes: list[SubBox]) -> list[SubBox]:
    """Every box halved once along its :func:`split_axis`."""
    return [half for b in boxes for half in b.split(split_axis(b))]


SPLIT_WEIGHT = {"omega_scale": 3.0, "zeta_scale": 0.25, "kp_scale": 2.0}


def split_axis(box: SubBox, shares: dict[str, float] | None = None) -> str:
    """The axis to halve.

    With *shares* (a certified leaf's :func:`contributions`, all finite and not all zero) the
    axis that carries most of its perturbation bound; otherwise the largest relative width times
    :data:`SPLIT_WEIGHT`. Either only orders the splits (soundness does not depend on it): the
    frequency moves both ``omega^2`` and ``zeta omega`` and weighs most, then ``k_p``; the
    damping barely matters (on the paper's redesign a sub-box closes with the damping's whole
    +-20 %). An axis of zero width is never chosen while another has width.
    """
    rel = {a: float((hi - lo) / ((hi + lo) / 2)) for a, (lo, hi) in box.ranges().items()}
    if shares and all(math.isfinite(shares.get(a, math.nan)) for a in AXES):
        if any(shares[a] > 0 and rel[a] > 0 for a in AXES):
            return max(AXES, key=lambda a: (shares[a] if rel[a] > 0 else -1.0, -AXES.index(a)))
    return max(AXES, key=lambda a: (rel[a] * SPLIT_WEIGHT[a], -AXES.index(a)))


def tiles(leaves: list[SubBox], box: SubBox) -> bool:
    """Exact check that *leaves* cover *box*.

    Each leaf lies inside the box, interiors are pairwise disjoint and the volumes add up to the
    box's: a closed union of full volume is the whole box. Volumes and interiors are taken on the
    axes where the box has width (an axis with ``lo == hi`` has every leaf at that one value, and
    a zero volume would make the check vacuous); a box of zero width on every axis is covered by
    any leaf (each leaf is then that point).
    """
    axes = [a for a in AXES if getattr(box, a)[0] < getattr(box, a)[1]]
    if not leaves:
        return False
    for leaf in leaves:
        for a in AXES:
            (lo, hi), (blo, bhi) = getattr(leaf, a), getattr(box, a)
            if not blo <= lo <= hi <= bhi:
                return False
    for i, p in enumerate(leaves):
        for q in leaves[i + 1 :]:
            if all(
                max(getattr(p, a)[0], getattr(q, a)[0]) < min(getattr(p, a)[1], getattr(q, a)[1])
                for a in axes
            ):
                return False
    return sum((leaf.volume(axes) for leaf in leaves), Fraction(0)) == box.volume(axes)
