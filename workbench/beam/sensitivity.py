"""Derivatives of natural frequencies in the physical parameters, by automatic differentiation.

For a simple eigenvalue :math:`\\lambda_i = \\omega_i^2` with :math:`\\phi_i^T M \\phi_i = 1`,

.. math::

    \\frac{\\partial \\lambda_i}{\\partial p} = \\phi_i^T \\left(\\frac{\\partial K}{\\partial p}
    - \\lambda_i \\frac{\\partial M}{\\partial p}\\right) \\phi_i .

The matrix derivatives are never formed: AD differentiates the element Function in its
arguments ``(h, a, b, EI, rhoA)`` and the section expressions in the parameters, and the chain
rule sums them element by element, so the cost stays linear in the mesh size.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache
from typing import Any

import casadi as ca
import numpy as np
import scipy.sparse as sp

from workbench.beam.fem import (
    PARAMETERS,
    BeamModel,
    element_function,
    section_arguments,
    topology,
)
from workbench.beam.modal import check_modes, modal_analysis
from workbench.errors import ParameterError


@lru_cache(maxsize=1)
def element_residual_gradient() -> ca.Function:
    """``dg(args, v, lam)``: d[v^T (K_e - lam M_e) v] / d(h, a, b, EI, rhoA)."""
    args = ca.SX.sym("args", 5)
    v = ca.SX.sym("v", 4)
    lam = ca.SX.sym("lam")
    ke, me = element_function()(*ca.vertsplit(args))
    g = v.T @ (ke - lam * me) @ v
    return ca.Function("element_residual_gradient", [args, v, lam], [ca.gradient(g, args)])


_ARGUMENTS: dict[tuple[Any, ...], ca.Function] = {}


def piece_arguments(model: BeamModel) -> ca.Function:
    """``pieces(p) -> (args, jac)``: element arguments (5 x pieces) and their p-Jacobian.

    ``jac`` is d vec(args)/dp, vec column-major (piece by piece); cached per :func:`topology`.
    """
    key = topology(model)
    if key not in _ARGUMENTS:
        if len(_ARGUMENTS) > 64:
            _ARGUMENTS.clear()
        p = ca.SX.sym("p", len(PARAMETERS))
        P = {name: p[i] for i, name in enumerate(PARAMETERS)}
        args = ca.horzcat(*[ca.vertcat(*a) for _, a in section_arguments(model, P)])
        _ARGUMENTS[key] = ca.Function(
            "pieces", [p], [args, ca.jacobian(ca.vec(args), p)], ["p"], ["args", "jac"]
        )
    return _ARGUMENTS[key]


def piece_elements(model: BeamModel) -> np.ndarray:
    """Element index of every piece, in the order of :func:`piece_arguments`."""
    return np.array([e for e, _, _, _ in model.mesh.pieces], dtype=int)


def frequency_sensitivity(
    model: BeamModel, modes: int, parameters: Sequence[str]
) -> tuple[np.ndarray, np.ndarray]:
    """Natural frequencies and their derivatives in physical parameters, from AD.

    .. math::

        \\frac{\\partial \\omega_i}{\\partial p} = \\frac{1}{2\\omega_i} \\sum_e
        v_{ei}^T \\left(\\frac{\\partial K_e}{\\partial p}
        - \\omega_i^2 \\frac{\\partial M_e}{\\partial p}\\right) v_{ei}

    with :math:`v_{ei}` the element's part of mode :math:`i`; the element derivatives come from
    AD of the element Function and of the section expressions (chain rule, element by element).

    Parameters
    ----------
    model
        Mesh and parameter values.
    modes
        How many modes.
    parameters
        Dotted study paths from :data:`~workbench.beam.fem.PARAMETERS`.

    Returns
    -------
    omegas, derivatives
        Frequencies (rad/s) and an array of shape ``(modes, len(parameters))``.
    """
    for name in parameters:
        if name not in PARAMETERS:
            raise ParameterError(f"parameter must be one of {', '.join(PARAMETERS)}, got {name!r}")
    check_modes(model, modes)
    res = modal_analysis(model, modes)
    args_dm, jac_dm = piece_arguments(model)(ca.DM(model.values))
    args = args_dm.full()
    jac = sp.csc_matrix(jac_dm.sparse())  # (5 x pieces) x parameters, mostly zeros
    elements = piece_elements(model)
    m = len(elements)
    rows = 2 * elements[:, None] + np.arange(4)[None, :] - 2  # piece x 4 free-dof indices
    gradient = element_residual_gradient().map(m)
    dlam = np.empty((modes, len(PARAMETERS)))
    for i in range(modes):
        full = np.concatenate([[0.0, 0.0], res.shapes[:, i]])
        v = full[rows + 2].T  # 4 x pieces
        g = gradient(args, v, res.omegas[i] ** 2).full()  # 5 x pieces
        dlam[i] = jac.T @ g.ravel(order="F")  # chain rule through the section expressions
    columns = [PARAMETERS.index(n) for n in parameters]
    return res.omegas, dlam[:, columns] / (2 * res.omegas[:, None])
