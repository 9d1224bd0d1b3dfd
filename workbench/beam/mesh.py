"""Meshes of the cantilever: nodes, elements and the uniform pieces inside each element.

Two kinds (``beam.mesh``):

``uniform``
    ``elements`` equal elements, the paper's mesh (six elements, seven nodes). A patch edge inside
    an element splits only the integration, not the element: the cubic element then spans a
    stiffness jump, which converges only like :math:`O(h)`.
``conforming``
    The same nodes plus a node at every patch edge that is not within :data:`MERGE` element
    lengths of one already, so that every element has a uniform section and the usual
    :math:`O(h^4)` frequency convergence returns.

Positions are symbolic labels, ``"node:<i>"`` (at :math:`iL/n`), ``"start:<patch>"`` or
``"end:<patch>"``, so the same mesh yields expressions in the physical parameters. Which element
a label falls in is decided from the numeric values: the expressions are valid nearby. A patch
edge that coincides with a node takes the node's label, so the derivative in that patch's
position is not captured there (the frequencies have a kink in it at a node anyway).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

#: Conforming meshes add no node closer than this many element lengths to an existing one.
MERGE = 1e-3
_TOUCH = 1e-12


@dataclass(frozen=True)
class Mesh:
    """``nodes`` (labels in order) and ``pieces`` ``(element, left, right, covering patches)``."""

    nodes: tuple[str, ...]
    pieces: tuple[tuple[int, str, str, tuple[str, ...]], ...]

    @property
    def elements(self) -> int:
        return len(self.nodes) - 1

    @property
    def n_dof(self) -> int:
        """Free degrees of freedom: two per node, the clamped node's removed."""
        return 2 * self.elements

    @property
    def tip_dof(self) -> int:
        return self.n_dof - 2


def position(label: str, P: Mapping[str, Any], n: int) -> Any:
    """Position of a label along the beam (float or expression), *n* uniform elements."""
    kind, what = label.split(":")
    if kind == "node":
        return P["beam.length"] * int(what) / n
    start = P[f"beam.patches.{what}.start"]
    return start if kind == "start" else start + P[f"beam.patches.{what}.length"]


def build(
    P: Mapping[str, float], n: int, patches: list[tuple[str, str]], kind: str = "uniform"
) -> Mesh:
    """The mesh of *n* uniform elements (``kind`` uniform or conforming) with *patches*."""
    h = P["beam.length"] / n
    edges = []
    for patch, _ in patches:
        if P[f"beam.patches.{patch}.length"] > 0:
            edges += [f"start:{patch}", f"end:{patch}"]
    nodes = [(position(f"node:{i}", P, n), f"node:{i}") for i in range(n + 1)]
    if kind == "conforming":
        for label in edges:
            x = position(label, P, n)
            if all(abs(x - xn) > MERGE * h for xn, _ in nodes):
                nodes.append((x, label))
        nodes.sort()
    pieces = []
    for e, ((xl, ll), (xr, lr)) in enumerate(zip(nodes[:-1], nodes[1:], strict=True)):
        he = xr - xl
        points = [(xl, ll), (xr, lr)]
        for label in edges:
            x = position(label, P, n)
            if xl + _TOUCH * he < x < xr - _TOUCH * he:
                points.append((x, label))
        points.sort()
        for (x0, l0), (x1, l1) in zip(points[:-1], points[1:], strict=True):
            if x1 - x0 <= _TOUCH * he:
                continue
            mid = (x0 + x1) / 2
            cover = tuple(
                patch
                for patch, _ in patches
                if P[f"beam.patches.{patch}.length"] > 0
                and position(f"start:{patch}", P, n) <= mid <= position(f"end:{patch}", P, n)
            )
            pieces.append((e, l0, l1, cover))
    return Mesh(nodes=tuple(label for _, label in nodes), pieces=tuple(pieces))


def element_of(mesh: Mesh, x: float, P: Mapping[str, float], n: int) -> int:
    """Index of the element holding position *x* (the last one for the tip)."""
    for e in range(mesh.elements):
        if x <= position(mesh.nodes[e + 1], P, n):
            return e
    return mesh.elements - 1
