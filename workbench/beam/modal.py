"""Modal analysis of the FEM beam and the plants built from it.

Undamped modes solve :math:`K \\phi = \\omega^2 M \\phi`, normalised to
:math:`\\Phi^T M \\Phi = I` and signed so that the tip deflection is positive. With modal
coordinates :math:`q = \\Phi \\eta`, modal damping :math:`\\zeta` and eq 10,

.. math::

    \\ddot\\eta_i + 2\\zeta\\omega_i\\dot\\eta_i + \\omega_i^2 \\eta_i
        = -\\phi_i^T B_a\\,(u + d), \\qquad
    e_s = \\frac{B_s^T \\Phi \\eta}{\\gamma_s}, \\qquad w(L) = \\Phi_{tip}\\,\\eta .

Frequency sensitivities (AD) are in :mod:`workbench.beam.sensitivity`.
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
from workbench.plant import Plant, modal_plant
from workbench.study import Study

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
    if use_sparse and modes < n - 1:
        lam, vec = spla.eigsh(sp.csc_matrix(K), k=modes, M=sp.csc_matrix(M), sigma=0.0)
    else:
        Kd = K.toarray() if hasattr(K, "toarray") else np.asarray(K)
        Md = M.toarray() if hasattr(M, "toarray") else np.asarray(M)
        # the inverse problem M phi = mu K phi: its largest mu = 1/lambda keep full relative
        # accuracy, where LAPACK on (K, M) loses the lowest modes to the eigenvalue spread
        mu, vec = sla.eigh(Md, Kd, subset_by_index=[n - modes, n - 1])
        lam = 1.0 / mu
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


def modal_analysis(model: BeamModel, modes: int = 3, *, method: str = "auto") -> Modes:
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
    fem = matrices(model, method=method)
    omegas, shapes = eigen(fem.M, fem.K, modes, method=method)
    signs = np.where(shapes[model.tip_dof] < 0, -1.0, 1.0)
    return Modes(omegas=omegas, shapes=shapes * signs, model=model)


# ---------------------------------------------------------------- plants

_CACHE: dict[tuple[str, str], Plant] = {}


def _build_plant(study: Study, name: str, k: int) -> Plant:
    from workbench.beam.calibrate import effective_study

    used = effective_study(study)
    model = BeamModel.from_study(used)
    check_modes(model, k)
    fem = matrices(model)
    res = modal_analysis(model, k)
    phi = res.shapes
    b = -(phi.T @ fem.B_a)
    c_tip = phi[fem.tip_dof, :]
    if study.plant.output == "sensor_voltage":
        if not fem.gamma_s > 0:
            raise ParameterError(
                "beam.patches.sensor must have positive width, length and capacitance for "
                f"plant.output = 'sensor_voltage', got gamma_s = {fem.gamma_s:.3g}"
            )
        c = (phi.T @ fem.B_s) / fem.gamma_s
    else:
        c = c_tip
    return modal_plant(
        name=name,
        omegas=res.omegas,
        zetas=np.full(k, study.plant.damping_ratio),
        b_modal=b,
        c_modal=c,
        c_tip_modal=c_tip,
        output_label=study.plant.output,
    )


def plant_for(study: Study, which: str) -> Plant:
    """The ``"design"`` (``plant.design_modes``) or ``"truth"`` (``plant.truth_modes``) plant.

    Input ``u`` = actuator voltage (eq 10), ``d`` enters with ``u``; output per
    ``plant.output`` (``sensor_voltage``: :math:`e_s = B_s^T q/\\gamma_s`, or
    ``tip_displacement``); ``C_tip`` is always the tip deflection; modal damping
    ``plant.damping_ratio``; parameters as given or calibrated per ``calibration.mode``.

    Parameters
    ----------
    study
        The study; plants are cached per :attr:`~workbench.study.Study.hash`.
    which
        ``"design"`` or ``"truth"``.

    Returns
    -------
    Plant

    Raises
    ------
    ParameterError
        For another *which*, more modes than the mesh has, or a sensor without capacitance.

    Examples
    --------
    >>> import workbench as wb
    >>> plant = wb.plant_for(wb.load_study(), "design")
    >>> plant.state_labels, round(plant.natural_frequencies_rad_s[0], 3)
    (('eta_1', 'eta_1_dot'), 8.828)
    """
    if which not in ("design", "truth"):
        raise ParameterError(f"plant must be one of design, truth, got {which!r}")
    key = (study.hash, which)
    if key not in _CACHE:
        k = study.plant.design_modes if which == "design" else study.plant.truth_modes
        _CACHE[key] = _build_plant(study, which, k)
    return _CACHE[key]


def design_plant(study: Study) -> Plant:
    """The design model of Section III (``plant.design_modes`` modes, n = 2 by default)."""
    return plant_for(study, "design")


def truth_plant(study: Study) -> Plant:
    """The truth model (``plant.truth_modes`` modes, 3 by default) from the same FEM."""
    return plant_for(study, "truth")


def deflection(
    model: BeamModel, shapes: np.ndarray, points_per_element: int = 8
) -> tuple[np.ndarray, np.ndarray]:
    """Mode shapes :math:`w(x)` by Hermite interpolation: ``(x, W)``, W is points by modes."""
    xn = model.node_positions()
    full = np.vstack([np.zeros((2, shapes.shape[1])), shapes])
    xs, rows = [0.0], [np.zeros(shapes.shape[1])]
    for e in range(model.mesh.elements):
        h = xn[e + 1] - xn[e]
        for j in range(1, points_per_element + 1):
            x_local = h * j / points_per_element
            N = np.array(shape(x_local, h), dtype=float)
            xs.append(xn[e] + x_local)
            rows.append(N @ full[2 * e : 2 * e + 4])
    return np.array(xs), np.array(rows)
