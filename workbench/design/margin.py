r"""The strict KYP margin of a design: how far :math:`W_m(s)(s + p_0)` is inside SPR.

The relative-degree-2 proof (eqs 24-29, claim ``kyp-rel-deg-2``) needs :math:`P > 0`,
:math:`Q > 0` with :math:`P A + A^T P = -Q`, :math:`P b = c` for a realisation of
:math:`G(s) = W_m(s)(s + p_0) = k_m (s + p_0)/(s^2 + b_1 s + b_0)`. The margin is the optimum
``t`` of the strict LMI of :func:`workbench.verify.lmi.kyp_lmi` (``t I <= P``,
``P A + A^T P <= -t I``, on a balanced, unit-scaled realisation), re-checked twice: in numpy
(the relative margin ``min(lambda_min(P)/|P|, lambda_min(Q)/(|P| |A|))``) and over the
rationals (:func:`workbench.verify.exact.exact_margin`, which proves a lower bound on that
relative margin). Only the exact number is used as the design constraint.

The condition involves the reference model and ``p0`` only, never the plant: every plant's
own :math:`(A_c, B_1, C_c)` has the transfer function :math:`G`, so a margin proven here holds
for every plant of an uncertainty box (the robustness argument of :mod:`workbench.design.robust`).
The frequency-domain cross-check: :math:`G` is SPR exactly when :math:`0 < p_0 < b_1`
(:mod:`workbench.verify.regions`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from workbench.verify.exact import exact_margin
from workbench.verify.lmi import kyp_lmi
from workbench.verify.realisation import Triple, balanced, triple
from workbench.verify.spr import spr_test


@dataclass(frozen=True)
class KypMargin:
    """Strict KYP margin of one design.

    Attributes
    ----------
    margin : float or None
        The margin proven over the rationals (a lower bound on the numpy-checked one); None
        when the strict condition could not be proven.
    numeric : float or None
        The numpy-checked relative margin of the solver's P.
    spr : bool
        The exact frequency-domain verdict on :math:`W_m(s)(s + p_0)`.
    analytic : float
        :math:`(b_1 - p_0)/b_1`, the relative distance to the SPR boundary.
    reason : str
        How the verdict was reached.
    """

    margin: float | None
    numeric: float | None
    spr: bool
    analytic: float
    reason: str

    def to_dict(self) -> dict[str, Any]:
        return {
            "margin": self.margin,
            "numeric": self.numeric,
            "spr": self.spr,
            "analytic_relative_margin": self.analytic,
            "reason": self.reason,
        }


def g_triple(k_m: float, p0: float, b1: float, b0: float) -> Triple:
    """Balanced, unit-scaled realisation of :math:`k_m (s + p_0)/(s^2 + b_1 s + b_0)`."""
    A = np.array([[0.0, 1.0], [-b0, -b1]])
    raw = triple(A, [0.0, 1.0], [k_m * p0, k_m], name="W_m(s)(s + p0)")
    return balanced(raw)[0]


def kyp_margin(
    *, k_m: float, p0: float, b1: float, b0: float, solvers: tuple[str, ...] = ("CLARABEL",)
) -> KypMargin:
    """The strict KYP margin of :math:`W_m(s)(s + p_0)`, proven over the rationals.

    Parameters
    ----------
    k_m, b1, b0 : float
        :math:`W_m = k_m/(s^2 + b_1 s + b_0)`.
    p0 : float
        The filter pole.
    solvers : tuple of str
        cvxpy solvers for :func:`~workbench.verify.lmi.kyp_lmi` (one is enough: every verdict
        is re-checked without the solver).
    """
    fd = spr_test([k_m, k_m * p0], [1.0, b1, b0], grid_points=0)
    analytic = (b1 - p0) / b1
    sys = g_triple(k_m, p0, b1, b0)
    not_spr = None if fd.spr else fd.reason
    lmi = kyp_lmi(sys, strict=True, solvers=solvers, not_certified_by_fd=not_spr)
    if lmi.verdict != "holds" or lmi.P is None or lmi.margin is None:
        return KypMargin(None, None, fd.spr, analytic, f"strict KYP {lmi.verdict}: {lmi.reason}")
    proof = exact_margin(sys.A, sys.B, sys.C, lmi.P, 0.999 * lmi.margin)
    if proof["margin"] is None:
        return KypMargin(
            None, lmi.margin, fd.spr, analytic, "numpy re-check passed, the exact one did not"
        )
    return KypMargin(
        proof["margin"],
        lmi.margin,
        fd.spr,
        analytic,
        f"strict KYP holds; margin proven over the rationals ({proof['tries']} tries)",
    )


def design_margin(mrac: Any) -> KypMargin:
    """:func:`kyp_margin` of a study's ``mrac`` table (``W_m = k_m / (s^2 + b1 s + b0)``)."""
    num, den = mrac.reference_num, mrac.reference_den
    return kyp_margin(k_m=float(num[0]), p0=float(mrac.p0), b1=float(den[1]), b0=float(den[2]))
