"""Exact state-space data of a closed loop that is affine in its state and inputs.

:func:`affine_model` reads ``(A, B, C, D)`` from a CasADi Function ``(x, d, r, on[, v]) -> (xdot,
y[, s])`` and proves, on the symbolic expression graph, that the Function is affine: states whose
derivative is identically zero (theta of the non-adaptive controllers) are frozen at their
``x0`` values and removed, and the Jacobian of what remains with respect to the remaining states
and the inputs must not depend on them at all (a structural test: a dependence that cancels
makes the test fail, never pass). The numbers are the Jacobian evaluated in double precision.

Unlike :func:`workbench.worstcase.linear.bounds.linearise`, which checks linearity at random points,
this is a proof, which the certified bounds need.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from workbench.worstcase.certify.certificate import NOT_AFFINE, NOT_AT_REST, Failed


@dataclass(frozen=True, eq=False)
class AffineModel:
    """``xdot = A x + B u, z = C x + D u`` about the rest state (``x`` the deviation from ``x0``).

    Attributes
    ----------
    inputs, outputs : tuple of str
        Names of the columns of ``B`` and of the rows of ``C``.
    states : tuple of str
        Labels of the states kept (the frozen ones removed).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    states: tuple[str, ...]

    def channel(self, output: str, input_: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """``(A, b, c, d)`` of one output-input pair."""
        i, j = self.outputs.index(output), self.inputs.index(input_)
        return self.A, self.B[:, [j]], self.C[[i], :], float(self.D[i, j])


def affine_model(
    function: ca.Function,
    x0: np.ndarray,
    *,
    inputs: tuple[str, ...] = ("d",),
    outputs: tuple[str, ...] = ("y",),
    fixed: dict[str, float] | None = None,
    labels: tuple[str, ...] | None = None,
) -> AffineModel | Failed:
    """The affine model of *function* about ``x0``, or :class:`Failed` saying why there is none.

    Parameters
    ----------
    function : casadi.Function
        Named inputs ``x`` and *inputs* (plus those in *fixed*), named outputs ``xdot`` and
        *outputs*.
    x0 : numpy.ndarray
        Rest state: ``xdot`` and every output must vanish exactly there with zero inputs.
    inputs, outputs : tuple of str
        Free inputs (columns of ``B``) and outputs (rows of ``C``).
    fixed : dict, optional
        Values of the remaining inputs (default ``r = 0, on = 1``).
    labels : tuple of str, optional
        State labels (default ``x0, x1, ...``).
    """
    fixed = {"r": 0.0, "on": 1.0} if fixed is None else fixed
    n = int(function.size1_in(function.index_in("x")))
    x0 = np.asarray(x0, float).ravel()
    labels = labels or tuple(f"x{i}" for i in range(n))
    x = ca.SX.sym("x", n)
    u = [ca.SX.sym(name) for name in inputs]
    args: dict[str, Any] = {"x": x, **dict(zip(inputs, u, strict=True)), **fixed}
    out = function.call(args)
    xdot = ca.SX(out["xdot"])
    frozen = [i for i in range(n) if xdot[i].is_zero()]
    active = [i for i in range(n) if i not in frozen]
    xa = ca.SX.sym("xa", len(active))
    full = ca.vertcat(*[xa[active.index(i)] if i in active else ca.SX(x0[i]) for i in range(n)])
    sub = function.call({**args, "x": full})
    rows = ca.vertcat(*[ca.SX(sub["xdot"])[i] for i in active])
    outs = ca.vertcat(*[ca.SX(sub[name]) for name in outputs])
    z = ca.vertcat(xa, *u)
    jac = ca.jacobian(ca.vertcat(rows, outs), z)
    if ca.depends_on(jac, z):
        return Failed(
            NOT_AFFINE,
            "the loop is not affine in its state and inputs (its Jacobian depends on them)",
        )
    value = ca.Function("affine_at_rest", [xa, *u], [ca.vertcat(rows, outs)])
    rest = np.array(value(x0[active], *[0.0] * len(u)), float).ravel()
    if np.any(rest != 0):
        return Failed(
            NOT_AT_REST, "the loop is not at rest at its initial state (x0 is not an equilibrium)"
        )
    J = np.array(ca.Function("affine_jac", [xa, *u], [jac])(x0[active], *[0.0] * len(u)), float)
    na = len(active)
    return AffineModel(
        A=J[:na, :na],
        B=J[:na, na:],
        C=J[na:, :na],
        D=J[na:, na:],
        inputs=tuple(inputs),
        outputs=tuple(outputs),
        states=tuple(labels[i] for i in active),
    )
