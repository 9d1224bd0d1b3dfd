"""Modal analysis of the FEM beam: natural frequencies and mass-normalised mode shapes.

Undamped modes solve :math:`K \\phi = \\omega^2 M \\phi`, normalised to
:math:`\\Phi^T M \\Phi = I` and signed so that the tip deflection is positive. The plants built
from them are in :mod:`workbench.plant.from_study`, frequency sensitivities (AD) in
:mod:`workbench.beam.sensitivity`, mesh convergence in :mod:`workbench.beam.convergence`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from workbench.beam.fem import (
    BeamModel,
    FemMatrices,
    shape,
    sparse_matrices,
)
from workbench.errors import ParameterError

#: Meshes with more free degrees of freedom than this use the sparse path.
DENSE_LIMIT = 400


@dataclass(frozen=True, eq=False)
class Modes:
    """The first modes of a mesh: ``omegas`` (rad/s) and M-normalised ``shapes`` (dof x k)."""

    omegas: np.ndarray
    shapes: np.ndarray
    model: BeamModel

    @property
    def hz(self) -> np.ndarray:
        return self.omegas / (2 * np.pi)


def check_modes(model: BeamModel, modes: int) -> None:
    """ParameterError unless *modes* is an integer in ``1..model.n_dof``."""
    if isinstance(modes, bool) or not isinstance(modes, int | np.integer) or modes < 1:
        raise ParameterError(f"modes must be an integer >= 1, got {modes!r}")
    if modes > model.n_dof:
        raise ParameterError(
            f"modes must be <= {model.n_dof} (2 x {model.mesh.elements} elements: the mesh has "
            f"that many), got {modes}"
        )


_SINGULAR = (
    "beam and beam.patches dimensions and moduli must give positive definite mass and stiffness "
    "matrices; these span too many orders of magnitude for floating point (check "
    "beam.thickness, beam.youngs_modulus, beam.density and the patches' thickness and moduli)"
)


def eigen(M: Any, K: Any, modes: int, *, method: str = "auto") -> tuple[np.ndarray, np.ndarray]:
    """Lowest *modes* eigenpairs of :math:`K\\phi = \\lambda M\\phi`.

    *method* is ``dense`` (LAPACK on the inverse problem :math:`M\\phi = \\lambda^{-1} K\\phi`),
    ``sparse`` (ARPACK shift-invert at 0) or ``auto``.

    Returns :math:`\\omega = \\sqrt{\\lambda}` (ascending) and M-normalised vectors.
    """
    if method not in ("auto", "dense", "sparse"):
        raise ParameterError(f"method must be one of auto, dense, sparse, got {method!r}")
    n = M.shape[0]
    use_sparse = method == "sparse" or (method == "auto" and n > DENSE_LIMIT)
    try:
        if use_sparse and modes < n - 1:
            lam, vec = spla.eigsh(sp.csc_matrix(K), k=modes, M=sp.csc_matrix(M), sigma=0.0)
        else:
            Kd = K.toarray() if hasattr(K, "toarray") else np.asarray(K)
            Md = M.toarray() if hasattr(M, "toarray") else np.asarray(M)
            # the inverse problem M phi = mu K phi: its largest mu = 1/lambda keep full relative
            # accuracy, where LAPACK on (K, M) loses the lowest modes to the eigenvalue spread
            mu, vec = sla.eigh(Md, Kd, subset_by_index=[n - modes, n - 1])
            lam = 1.0 / mu
    except (np.linalg.LinAlgError, ValueError, RuntimeError, ArithmeticError) as exc:
        raise ParameterError(_SINGULAR + f" ({type(exc).__name__}: {str(exc)[:80]})") from None
    if not (np.all(np.isfinite(lam)) and np.all(lam > 0)):
        raise ParameterError(_SINGULAR + " (non-positive or non-finite eigenvalues)")
    order = np.argsort(lam)
    lam, vec = lam[order], vec[:, order]
    norms = np.sqrt(np.einsum("ik,ik->k", vec, M @ vec))
    return np.sqrt(np.maximum(lam, 0.0)), vec / norms


def matrices(model: BeamModel, *, method: str = "auto") -> FemMatrices:
    """FEM matrices, assembled by the mapped element Function; dense arrays for small meshes.

    (:func:`~workbench.beam.fem.dense_matrices`, the symbolic model evaluated, gives the same
    numbers; it is what AD differentiates, but building it costs more for a large mesh.)
    """
    fem = sparse_matrices(model)
    if method == "sparse" or (method == "auto" and model.n_dof > DENSE_LIMIT):
        return fem
    return replace(fem, M=fem.M.toarray(), K=fem.K.toarray())


def modal_analysis(
    model: BeamModel, modes: int = 3, *, method: str = "auto", fem: FemMatrices | None = None
) -> Modes:
    """The first *modes* natural frequencies and mode shapes of *model*.

    Parameters
    ----------
    model
        Mesh and parameter values.
    modes
        How many modes, at most ``model.n_dof``.
    method
        ``auto`` (dense up to :data:`DENSE_LIMIT` degrees of freedom, sparse above),
        ``dense`` or ``sparse``.
    fem
        The model's matrices when the caller already has them (``matrices(model, method)``).

    Returns
    -------
    Modes
        Frequencies (rad/s, ascending) and M-normalised shapes with a positive tip deflection.

    Raises
    ------
    ParameterError
        If *modes* is not an integer in ``1..model.n_dof``.
    """
    check_modes(model, modes)
    fem = matrices(model, method=method) if fem is None else fem
    omegas, shapes = eigen(fem.M, fem.K, modes, method=method)
    signs = np.where(shapes[model.tip_dof] < 0, -1.0, 1.0)
    return Modes(omegas=omegas, shapes=shapes * signs, model=model)


def deflection(
    model: BeamModel, shapes: np.ndarray, points_per_element: int = 8
) -> tuple[np.ndarray, np.ndarray]:
    """Mode shapes :math:`w(x)` by Hermite interpolation: ``(x, W)``, W is points by modes.

    *points_per_element* equally spaced points in every element (its right end included), the
    clamp first; the cubics :func:`~workbench.beam.fem.shape` evaluated for all elements at once.
    """
    xn = model.node_positions()
    k = shapes.shape[1]
    full = np.vstack([np.zeros((2, k)), shapes]).reshape(-1, 2, k)  # node x (w, w') x mode
    h = np.diff(xn)[:, None]  # element x 1
    s = np.arange(1, points_per_element + 1)[None, :] / points_per_element  # 1 x point
    n0, n1, n2, n3 = shape(s * h, h)  # each element x point
    left, right = full[:-1], full[1:]
    W = (
        n0[..., None] * left[:, None, 0]
        + n1[..., None] * left[:, None, 1]
        + n2[..., None] * right[:, None, 0]
        + n3[..., None] * right[:, None, 1]
    )
    x = (xn[:-1, None] + s * h).ravel()
    return np.concatenate([[0.0], x]), np.vstack([np.zeros((1, k)), W.reshape(-1, k)])
