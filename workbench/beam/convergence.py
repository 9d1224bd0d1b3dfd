"""Mesh convergence of the natural frequencies: the converged mesh of the truth plant.

Conforming meshes (a node at every patch edge, :mod:`workbench.beam.mesh`) built on
:math:`n_0, 2n_0, 4n_0, \\dots` uniform elements are solved in turn. The first mesh whose
lowest ``modes`` natural frequencies differ from the previous mesh's by less than ``tolerance``
(relative, every mode) is the converged one:

.. math::

    \\max_{i \\le k} \\frac{|\\omega_i^{(j)} - \\omega_i^{(j-1)}|}{\\omega_i^{(j-1)}} < \\tau .

On a conforming mesh every element has a uniform section, so the Hermite elements converge like
:math:`O(h^4)` and each refinement divides the change by about 16. Round-off of the eigensolver
(about :math:`10^{-8}` relative) bounds the useful tolerance from below.

The study is read only through the parameter values, so the result is cached per beam (not per
study hash): every consumer of the truth plant (scenarios, worst cases, Monte Carlo, the report)
reuses one convergence study per process.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from functools import lru_cache
from typing import Any

import numpy as np

from workbench.beam.fem import BeamModel
from workbench.beam.modal import modal_analysis
from workbench.errors import ParameterError

#: Uniform element count of the first (coarsest) mesh of the refinement: the paper's six.
BASE_ELEMENTS = 6
#: The refinement stops without convergence beyond this many uniform elements.
MAX_ELEMENTS = 6 * 2**8
#: Tolerances below this are lost in the eigensolver's round-off.
MIN_TOLERANCE = 1e-6


@dataclass(frozen=True)
class MeshLevel:
    """One mesh of the refinement: uniform count, elements with the patch-edge nodes, result."""

    uniform_elements: int
    elements: int
    rad_s: tuple[float, ...]
    hz: tuple[float, ...]
    #: Relative change of each frequency from the previous mesh (None for the first).
    change: tuple[float, ...] | None


@dataclass(frozen=True)
class MeshConvergence:
    """The refinement sequence and the mesh it settled on (the last level when converged)."""

    mesh: str
    with_patches: bool
    modes: int
    tolerance: float
    converged: bool
    levels: tuple[MeshLevel, ...]

    @property
    def final(self) -> MeshLevel:
        return self.levels[-1]

    @property
    def uniform_elements(self) -> int:
        """Uniform element count of the converged mesh (nodes at the patch edges added)."""
        return self.final.uniform_elements

    def model(self, base: BeamModel) -> BeamModel:
        """*base* on the converged mesh."""
        return replace(base, elements=self.uniform_elements, mesh_kind="conforming")

    def to_dict(self) -> dict[str, Any]:
        """Plain data for a result's JSON (``levels`` a list of dicts)."""
        out = asdict(self)
        out["levels"] = [asdict(level) for level in self.levels]
        out["uniform_elements"] = self.uniform_elements
        out["elements"] = self.final.elements
        return out


def check_tolerance(tolerance: float, field: str = "tolerance") -> None:
    """ParameterError unless *tolerance* is a number in ``[MIN_TOLERANCE, 0.1)``."""
    if isinstance(tolerance, bool) or not isinstance(tolerance, int | float):
        raise ParameterError(
            f"{field} must be a number in [{MIN_TOLERANCE:g}, 0.1), got {tolerance!r}"
        )
    if not MIN_TOLERANCE <= tolerance < 0.1:
        raise ParameterError(
            f"{field} must be a number in [{MIN_TOLERANCE:g}, 0.1), got {tolerance}"
        )


def converge_mesh(
    model: BeamModel,
    *,
    modes: int = 3,
    tolerance: float = 1e-3,
    base_elements: int = BASE_ELEMENTS,
    max_elements: int = MAX_ELEMENTS,
) -> MeshConvergence:
    """Refine a conforming mesh by halving until the first *modes* frequencies settle.

    Parameters
    ----------
    model
        Parameter values, faces and ``with_patches`` of the beam; its own mesh is ignored.
    modes
        How many of the lowest modes must settle.
    tolerance
        Largest relative change between two successive meshes that counts as converged.
    base_elements
        Uniform element count of the first mesh; each refinement doubles it.
    max_elements
        The refinement gives up (``converged`` False) beyond this uniform element count.

    Returns
    -------
    MeshConvergence
        Every mesh solved, with its frequencies and relative changes. Cached per beam.

    Raises
    ------
    ParameterError
        For a tolerance outside ``[MIN_TOLERANCE, 0.1)`` or fewer than 2 base elements.
    """
    check_tolerance(tolerance)
    if isinstance(base_elements, bool) or not isinstance(base_elements, int) or base_elements < 2:
        raise ParameterError(f"base_elements must be an integer >= 2, got {base_elements!r}")
    return _converge(
        model.values,
        model.faces,
        model.with_patches,
        int(modes),
        float(tolerance),
        base_elements,
        int(max_elements),
    )


@lru_cache(maxsize=32)
def _converge(
    values: tuple[float, ...],
    faces: tuple[str, str],
    with_patches: bool,
    modes: int,
    tolerance: float,
    base_elements: int,
    max_elements: int,
) -> MeshConvergence:
    base = BeamModel(
        elements=base_elements,
        values=values,
        faces=faces,
        with_patches=with_patches,
        mesh_kind="conforming",
    )
    levels: list[MeshLevel] = []
    previous: np.ndarray | None = None
    n = base_elements
    converged = False
    while n <= max_elements:
        model = replace(base, elements=n)
        omegas = modal_analysis(model, modes).omegas
        change = None if previous is None else np.abs(omegas - previous) / previous
        levels.append(
            MeshLevel(
                uniform_elements=n,
                elements=model.mesh.elements,
                rad_s=tuple(float(w) for w in omegas),
                hz=tuple(float(w / (2 * np.pi)) for w in omegas),
                change=None if change is None else tuple(float(c) for c in change),
            )
        )
        if change is not None and float(np.max(change)) < tolerance:
            converged = True
            break
        previous = omegas
        n *= 2
    return MeshConvergence(
        mesh="conforming",
        with_patches=with_patches,
        modes=modes,
        tolerance=tolerance,
        converged=converged,
        levels=tuple(levels),
    )
