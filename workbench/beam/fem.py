"""Euler-Bernoulli cantilever of Hermite cubic elements with bonded PZT patches (Section II).

The beam of length :math:`L` is clamped at :math:`x = 0` and divided into ``elements`` equal
elements of length :math:`h = L/n`; each node carries deflection :math:`w` and slope
:math:`w'`. Over a sub-interval :math:`[a, b]` of an element where the section is uniform,

.. math::

    K_e = \\int_a^b EI\\, N''^T N''\\,dx, \\qquad M_e = \\int_a^b \\rho A\\, N^T N\\,dx,

integrated by 4-point Gauss quadrature (exact: the integrands are polynomials of degree 2 and
6). Patch edges need not coincide with nodes: each element is split at the patch edges inside
it and every piece gets its own composite section (:func:`workbench.beam.piezo.section`).

The element integral is one CasADi ``Function`` of :math:`(h, a, b, EI, \\rho A)`. The
symbolic model (:func:`symbolic_fem`) calls it on expressions of the physical parameters
(:data:`PARAMETERS`), so derivatives come from automatic differentiation; the numeric path for
large meshes (:func:`sparse_matrices`) maps the same Function over all pieces at once and
assembles ``scipy.sparse`` matrices.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from functools import cached_property, lru_cache
from typing import Any

import casadi as ca
import numpy as np
import scipy.sparse as sp

from workbench.beam import mesh as mesh_
from workbench.beam import piezo
from workbench.errors import ParameterError, describe

PATCHES = ("actuator", "sensor")
MESH_KINDS = ("uniform", "conforming")
PATCH_FIELDS = (
    "start",
    "length",
    "width",
    "thickness",
    "youngs_modulus",
    "density",
    "d31",
    "permittivity",
)
#: The physical parameters of the symbolic model, as dotted study paths, in vector order.
PARAMETERS: tuple[str, ...] = (
    "beam.length",
    "beam.width",
    "beam.thickness",
    "beam.density",
    "beam.youngs_modulus",
) + tuple(f"beam.patches.{p}.{f}" for p in PATCHES for f in PATCH_FIELDS)


@dataclass(frozen=True)
class BeamModel:
    """Numeric description of one mesh: parameter values, patch faces, element count.

    ``with_patches=False`` is the bare beam (no wafer mass, stiffness or coupling).
    """

    elements: int
    values: tuple[float, ...]
    faces: tuple[str, str] = ("top", "bottom")
    with_patches: bool = True
    mesh_kind: str = "uniform"

    def __post_init__(self) -> None:
        if self.mesh_kind not in MESH_KINDS:
            raise ParameterError(
                f"beam.mesh must be one of {', '.join(MESH_KINDS)}, got {describe(self.mesh_kind)}"
            )
        if isinstance(self.elements, bool) or not isinstance(self.elements, int | np.integer):
            raise ParameterError(f"elements must be an integer >= 1, got {describe(self.elements)}")
        if self.elements < 1:
            raise ParameterError(f"elements must be an integer >= 1, got {self.elements}")
        if len(self.values) != len(PARAMETERS):
            raise ParameterError(
                f"values must have {len(PARAMETERS)} entries, got {len(self.values)}"
            )

    @classmethod
    def from_study(
        cls, study: Any, *, elements: int | None = None, with_patches: bool = True
    ) -> BeamModel:
        """The model of a :class:`~workbench.study.model.Study` (optionally another element
        count)."""
        raw = study.model_dump(mode="python")
        values = []
        for name in PARAMETERS:
            node: Any = raw
            for key in name.split("."):
                node = node[key]
            values.append(float(node))
        patches = study.beam.patches
        return cls(
            elements=study.beam.elements if elements is None else elements,
            values=tuple(values),
            faces=(patches.actuator.face, patches.sensor.face),
            with_patches=with_patches,
            mesh_kind=study.beam.mesh,
        )

    @property
    def parameters(self) -> dict[str, float]:
        return dict(zip(PARAMETERS, self.values, strict=True))

    def value(self, name: str) -> float:
        return self.values[PARAMETERS.index(name)]

    def with_value(self, name: str, value: float) -> BeamModel:
        """A copy with one parameter replaced."""
        values = list(self.values)
        values[PARAMETERS.index(name)] = float(value)
        return replace(self, values=tuple(values))

    @cached_property
    def mesh(self) -> mesh_.Mesh:
        """Nodes and uniform pieces (:mod:`workbench.beam.mesh`)."""
        return mesh_.build(self.parameters, self.elements, self.active_patches(), self.mesh_kind)

    @property
    def n_dof(self) -> int:
        """Free degrees of freedom (the clamped node's two are removed)."""
        return self.mesh.n_dof

    @property
    def tip_dof(self) -> int:
        """Index of the tip deflection among the free degrees of freedom."""
        return self.mesh.tip_dof

    def node_positions(self) -> np.ndarray:
        """Numeric node positions (m), the clamp first."""
        P = self.parameters
        return np.array([mesh_.position(lab, P, self.elements) for lab in self.mesh.nodes])

    def active_patches(self) -> list[tuple[str, str]]:
        """``(patch, face)`` of the wafers present (none on the bare beam)."""
        return list(zip(PATCHES, self.faces, strict=True)) if self.with_patches else []


# ---------------------------------------------------------------- shape functions


def shape(x: Any, h: Any) -> list[Any]:
    """Hermite cubics :math:`N(x)` on an element of length *h*, DOFs ``(w1, w1', w2, w2')``."""
    s = x / h
    return [
        1 - 3 * s**2 + 2 * s**3,
        h * (s - 2 * s**2 + s**3),
        3 * s**2 - 2 * s**3,
        h * (s**3 - s**2),
    ]


def shape_slope(x: Any, h: Any) -> list[Any]:
    """:math:`N'(x)`."""
    s = x / h
    return [(6 * s**2 - 6 * s) / h, 1 - 4 * s + 3 * s**2, (6 * s - 6 * s**2) / h, 3 * s**2 - 2 * s]


def shape_curvature(x: Any, h: Any) -> list[Any]:
    """:math:`N''(x)`."""
    s = x / h
    return [(12 * s - 6) / h**2, (6 * s - 4) / h, (6 - 12 * s) / h**2, (6 * s - 2) / h]


@lru_cache(maxsize=1)
def element_function() -> ca.Function:
    """``hermite_element(h, a, b, EI, rhoA) -> (K, M)``: the 4x4 integrals over ``[a, b]``."""
    h, a, b, ei, rho_a = (ca.SX.sym(n) for n in ("h", "a", "b", "EI", "rhoA"))
    K = ca.SX.zeros(4, 4)
    M = ca.SX.zeros(4, 4)
    points, weights = np.polynomial.legendre.leggauss(4)
    for xi, wg in zip(points, weights, strict=True):
        x = (a + b) / 2 + (b - a) / 2 * float(xi)
        w = (b - a) / 2 * float(wg)
        n = ca.vertcat(*shape(x, h))
        c = ca.vertcat(*shape_curvature(x, h))
        K += w * ei * (c @ c.T)
        M += w * rho_a * (n @ n.T)
    return ca.Function(
        "hermite_element", [h, a, b, ei, rho_a], [K, M], ["h", "a", "b", "EI", "rhoA"], ["K", "M"]
    )


# ---------------------------------------------------------------- topology


def _coupling(
    model: BeamModel, P: Mapping[str, Any], patch: str, face: str
) -> list[tuple[int, Any]]:
    """Entries ``(free dof, value)`` of eq 6's vector :math:`B` for one patch."""
    if not model.with_patches:
        return []
    n, mesh, num = model.elements, model.mesh, model.parameters
    c = piezo.moment_coefficient(P, patch, face)
    entries: list[tuple[int, Any]] = []
    for label, sign in ((f"start:{patch}", 1), (f"end:{patch}", -1)):
        e = mesh_.element_of(mesh, mesh_.position(label, num, n), num, n)
        x0 = mesh_.position(mesh.nodes[e], P, n)
        he = mesh_.position(mesh.nodes[e + 1], P, n) - x0
        for k, slope in enumerate(shape_slope(mesh_.position(label, P, n) - x0, he)):
            dof = 2 * e + k - 2
            if dof >= 0:
                entries.append((dof, sign * c * slope))
    return entries


def section_arguments(model: BeamModel, P: Mapping[str, Any]) -> list[tuple[int, list[Any]]]:
    """Per piece: element index and the arguments ``(h, a, b, EI, rhoA)`` of the element."""
    n, mesh = model.elements, model.mesh
    faces = dict(model.active_patches())
    sections: dict[tuple[str, ...], tuple[Any, Any]] = {}
    positions: dict[str, Any] = {}

    def at(label: str) -> Any:
        if label not in positions:
            positions[label] = mesh_.position(label, P, n)
        return positions[label]

    out = []
    for e, left, right, cover in mesh.pieces:
        if cover not in sections:  # one expression per kind of section, shared by its pieces
            sections[cover] = piezo.section(P, [(p, faces[p]) for p in cover])
        x0 = at(mesh.nodes[e])
        out.append(
            (e, [at(mesh.nodes[e + 1]) - x0, at(left) - x0, at(right) - x0, *sections[cover]])
        )
    return out


# ---------------------------------------------------------------- symbolic model


def topology(model: BeamModel) -> tuple[Any, ...]:
    """What the symbolic expressions depend on besides the parameter values.

    Element count, faces, the mesh and the elements holding the patch edges; models with equal
    topology share one symbolic Function.
    """
    n, mesh, P = model.elements, model.mesh, model.parameters
    edges = tuple(
        mesh_.element_of(mesh, mesh_.position(f"{kind}:{patch}", P, n), P, n)
        for patch, _ in model.active_patches()
        for kind in ("start", "end")
    )
    return (n, model.faces, model.with_patches, mesh, edges)


_SYMBOLIC: dict[tuple[Any, ...], ca.Function] = {}


def symbolic_fem(model: BeamModel) -> ca.Function:
    """``fem(p) -> (M, K, B_a, B_s, gamma_a, gamma_s)`` with ``p`` ordered as :data:`PARAMETERS`.

    Dense matrices of the free degrees of freedom; the piece topology is that of *model*
    (cached per :func:`topology`).
    """
    key = topology(model)
    if key not in _SYMBOLIC:
        if len(_SYMBOLIC) > 64:
            _SYMBOLIC.clear()
        _SYMBOLIC[key] = _build_symbolic(model)
    return _SYMBOLIC[key]


def _build_symbolic(model: BeamModel) -> ca.Function:
    p = ca.SX.sym("p", len(PARAMETERS))
    P = {name: p[i] for i, name in enumerate(PARAMETERS)}
    nfull = model.n_dof + 2
    K = ca.SX.zeros(nfull, nfull)
    M = ca.SX.zeros(nfull, nfull)
    elem = element_function()
    for e, args in section_arguments(model, P):
        ke, me = elem(*args)
        dofs = list(range(2 * e, 2 * e + 4))
        K[dofs, dofs] = K[dofs, dofs] + ke
        M[dofs, dofs] = M[dofs, dofs] + me
    vectors = []
    for patch, face in zip(PATCHES, model.faces, strict=True):
        b = ca.SX.zeros(model.n_dof, 1)
        for dof, value in _coupling(model, P, patch, face):
            b[dof] = b[dof] + value
        vectors.append(b)
    gammas = [piezo.capacitance_term(P, patch) for patch in PATCHES]
    return ca.Function(
        "fem",
        [p],
        [M[2:, 2:], K[2:, 2:], vectors[0], vectors[1], gammas[0], gammas[1]],
        ["p"],
        ["M", "K", "B_a", "B_s", "gamma_a", "gamma_s"],
    )


@dataclass(frozen=True, eq=False)
class FemMatrices:
    """Numeric FEM data of a mesh.

    :math:`M \\ddot q + K q = -B_a e_a` (eq 10) and :math:`\\gamma_s e_s = B_s^T q` (eq 5).
    """

    M: Any  # ndarray or scipy.sparse matrix
    K: Any
    B_a: np.ndarray
    B_s: np.ndarray
    gamma_a: float
    gamma_s: float
    tip_dof: int


def dense_matrices(model: BeamModel) -> FemMatrices:
    """Evaluate :func:`symbolic_fem` at the model's values (dense numpy arrays)."""
    out = symbolic_fem(model)(ca.DM(model.values))
    M, K, ba, bs, ga, gs = (np.array(v) for v in out)
    return FemMatrices(
        M, K, ba.ravel(), bs.ravel(), float(ga.item()), float(gs.item()), model.tip_dof
    )


def sparse_matrices(model: BeamModel) -> FemMatrices:
    """The same matrices as :func:`dense_matrices`, assembled as ``scipy.sparse`` CSC.

    The element Function is mapped over all pieces in one call; nothing is symbolic per element.
    """
    P = model.parameters
    pieces = section_arguments(model, P)
    cols = np.array([args for _, args in pieces], dtype=float).T  # 5 x pieces
    m = cols.shape[1]
    k_all, m_all = element_function().map(m)(*[ca.DM(row).T for row in cols])
    k_blocks = k_all.full().reshape(4, m, 4).transpose(1, 0, 2)
    m_blocks = m_all.full().reshape(4, m, 4).transpose(1, 0, 2)
    first = 2 * np.array([e for e, _ in pieces]) - 2
    dofs = first[:, None] + np.arange(4)[None, :]
    rows = np.repeat(dofs, 4, axis=1).ravel()
    colsi = np.tile(dofs, (1, 4)).ravel()
    keep = (rows >= 0) & (colsi >= 0)
    shape_ = (model.n_dof, model.n_dof)

    def build(blocks: np.ndarray) -> sp.csc_matrix:
        data = blocks.reshape(m, 16).ravel()
        return sp.csc_matrix((data[keep], (rows[keep], colsi[keep])), shape=shape_)

    vectors = []
    for patch, face in zip(PATCHES, model.faces, strict=True):
        b = np.zeros(model.n_dof)
        for dof, value in _coupling(model, P, patch, face):
            b[dof] += value
        vectors.append(b)
    ga, gs = (float(piezo.capacitance_term(P, patch)) for patch in PATCHES)
    return FemMatrices(
        build(m_blocks), build(k_blocks), vectors[0], vectors[1], ga, gs, model.tip_dof
    )
