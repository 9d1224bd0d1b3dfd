r"""The l1 norm over :math:`[0, \infty)`: the validated finite part plus a proven exponential tail.

For a Hurwitz :math:`A` and :math:`h(t) = C e^{At} B`,

.. math::

    \int_0^\infty |h| = \int_0^T |h| + \int_T^\infty |h|,

the first part enclosed by :func:`~workbench.worstcase.validated.l1.l1_upper`. For the tail take
a decay rate :math:`\alpha > 0` and :math:`P \succ 0` with
:math:`(A + \alpha I)^T P + P (A + \alpha I) \preceq 0`. Along :math:`\dot x = A x` the storage
:math:`V = x^T P x` obeys :math:`\dot V \le -2 \alpha V`, and
:math:`|C x| \le \sqrt{C P^{-1} C^T}\, \sqrt{V}` (Cauchy-Schwarz in the :math:`P` inner
product). The impulse response starts at :math:`x(0) = B`, so

.. math::

    \int_T^\infty |h| \le \sqrt{C P^{-1} C^T}\, \sqrt{B^T P B}\; \frac{e^{-\alpha T}}{\alpha}.

:math:`P` and :math:`\alpha` come from a floating-point Lyapunov solve; they are then taken as
the exact rationals they represent, and :math:`P \succ 0` and the decay inequality are decided
exactly (symmetric Gaussian elimination over the rationals, :func:`workbench.verify.exact.
definiteness`). :math:`C P^{-1} C^T` and :math:`B^T P B` are exact rationals too; only the square
roots and the exponential are taken in ball arithmetic, rounded outward. Nothing the float solve
returned is trusted beyond being a candidate.

The horizon :math:`T` of the finite part is chosen long enough that the tail is a small share of
the whole (:data:`TAIL_SHARE`), up to :data:`MAX_HORIZON_FACTOR` times the given horizon; the
tail bound is proven at that :math:`T`, whatever it is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction

import numpy as np
import scipy.linalg as sla
from flint import arb, fmpq, fmpq_mat

from workbench.verify.exact import definiteness, rationals
from workbench.worstcase.validated.enclosures import float_up
from workbench.worstcase.validated.l1 import L1Bound, l1_float, l1_upper

__all__ = ["TAIL_SHARE", "TailBound", "l1_infinite", "tail_bound", "validated_l1"]

#: The finite horizon is lengthened until the tail is at most this share of the float l1 norm.
TAIL_SHARE = 1e-4
#: ... but never beyond this many times the horizon first given.
MAX_HORIZON_FACTOR = 64
#: Share of the slowest decay rate used as alpha (A + alpha I stays Hurwitz with a margin).
ALPHA_SHARE = 0.9


@dataclass(frozen=True)
class TailBound:
    """A proven upper bound of :math:`\\int_T^\\infty |C e^{At} B| dt`.

    Attributes
    ----------
    upper : float or None
        The bound (rounded up), or ``None`` when it could not be proven.
    alpha : float
        The decay rate used (exact as the float it is).
    reason : str or None
        Why there is no bound.
    """

    upper: float | None
    alpha: float = 0.0
    reason: str | None = None


def _fmpq_mat(M: list[list[Fraction]]) -> fmpq_mat:
    rows, cols = len(M), len(M[0])
    return fmpq_mat(rows, cols, [fmpq(v.numerator, v.denominator) for row in M for v in row])


def decay_rate(A: np.ndarray) -> float:
    """:data:`ALPHA_SHARE` times the slowest decay rate of *A* (0 when *A* is not Hurwitz)."""
    slowest = -float(np.max(np.linalg.eigvals(A).real)) if A.size else math.inf
    return ALPHA_SHARE * slowest if slowest > 0 else 0.0


def _decay_constant(A: np.ndarray, B: np.ndarray, C: np.ndarray) -> tuple[arb, float] | TailBound:
    """``(K, alpha)`` with :math:`\\int_T^\\infty |h| \\le K e^{-\alpha T}` for every T, proven
    once (module docstring), or the :class:`TailBound` that says why not."""
    A = np.atleast_2d(np.asarray(A, float))
    b = np.asarray(B, float).reshape(-1, 1)
    c = np.asarray(C, float).reshape(1, -1)
    n = A.shape[0]
    if n == 0 or not np.any(b) or not np.any(c):
        return arb(0), math.inf
    alpha = decay_rate(A)
    if alpha <= 0:
        return TailBound(None, reason="A is not Hurwitz: the response need not decay")
    try:
        P = sla.solve_continuous_lyapunov((A + alpha * np.eye(n)).T, -np.eye(n))
    except (np.linalg.LinAlgError, ValueError) as exc:
        return TailBound(None, alpha, f"the Lyapunov solve failed ({exc})")
    P = 0.5 * (P + P.T)
    if not np.all(np.isfinite(P)):
        return TailBound(None, alpha, "the Lyapunov solve gave a non-finite P")
    Pq = rationals(P)
    Pq = [[(Pq[i][j] + Pq[j][i]) / 2 for j in range(n)] for i in range(n)]
    Aq = rationals(A)
    a = Fraction(alpha)
    decay = [
        [
            -(
                sum(Aq[k][i] * Pq[k][j] for k in range(n))
                + sum(Pq[i][k] * Aq[k][j] for k in range(n))
                + 2 * a * Pq[i][j]
            )
            for j in range(n)
        ]
        for i in range(n)
    ]
    if definiteness(Pq) != "pd":
        return TailBound(None, alpha, "P is not positive definite in exact arithmetic")
    if definiteness(decay) == "indefinite":
        return TailBound(None, alpha, "the decay inequality fails in exact arithmetic")
    Pm = _fmpq_mat(Pq)
    cq = _fmpq_mat(rationals(c))
    bq = _fmpq_mat(rationals(b))
    out_gain = (cq * Pm.solve(cq.transpose()))[0, 0]  # C P^{-1} C^T, exact
    in_gain = (bq.transpose() * Pm * bq)[0, 0]  # B^T P B, exact
    return arb(out_gain).sqrt() * arb(in_gain).sqrt() / arb(alpha), alpha


def _tail_at(constant: tuple[arb, float], horizon: float) -> TailBound:
    K, alpha = constant
    if K == 0:
        return TailBound(0.0)
    upper = float_up(K * (-arb(alpha) * arb(horizon)).exp())
    if not math.isfinite(upper):
        return TailBound(None, alpha, "the tail bound is not finite")
    return TailBound(upper, alpha)


def tail_bound(A: np.ndarray, B: np.ndarray, C: np.ndarray, horizon: float) -> TailBound:
    r"""Proven :math:`\int_T^\infty |C e^{At} B|` for a Hurwitz *A* (module docstring)."""
    constant = _decay_constant(A, B, C)
    return constant if isinstance(constant, TailBound) else _tail_at(constant, horizon)


def l1_infinite(
    A: np.ndarray,
    B: np.ndarray,
    C: np.ndarray,
    D: float = 0.0,
    *,
    horizon: float,
) -> L1Bound:
    """Proven bounds of :math:`\\int_0^\\infty |C e^{At} B| dt + |D|` for a Hurwitz *A*.

    The finite part is taken over ``T >= horizon``, long enough that the tail bound (which decays
    as :math:`e^{-\alpha T}`) is :data:`TAIL_SHARE` of the float norm, at most
    :data:`MAX_HORIZON_FACTOR` x *horizon*.
    ``details`` gives ``finite_horizon_s``, ``finite`` (its upper bound), ``tail`` and ``alpha``.
    """
    A = np.atleast_2d(np.asarray(A, float))
    if not (math.isfinite(horizon) and horizon > 0):
        return L1Bound(None, None, False, f"horizon must be a finite number > 0, got {horizon}")
    if A.size and decay_rate(A) <= 0:
        return L1Bound(None, None, False, "A is not Hurwitz: no bound for all t")
    constant = _decay_constant(A, B, C)  # proven once: the tail bound is K exp(-alpha T)
    if isinstance(constant, TailBound):
        return L1Bound(None, None, False, f"tail not proven: {constant.reason}")
    K, alpha = float(constant[0].upper()), constant[1]
    scale = max(float(l1_float(A, B, C, horizon=horizon)), 1e-300)
    T = float(horizon)
    if K > 0 and K * math.exp(-alpha * T) > TAIL_SHARE * scale:
        T = min(math.log(K / (TAIL_SHARE * scale)) / alpha, MAX_HORIZON_FACTOR * float(horizon))
    tail = _tail_at(constant, T)
    if tail.upper is None:
        return L1Bound(None, None, False, f"tail not proven: {tail.reason}")
    finite = l1_upper(A, B, C, D, horizon=T)
    if not finite.certified or finite.upper is None:
        return L1Bound(None, None, False, f"finite part not validated: {finite.reason}")
    upper = float_up(arb(finite.upper) + arb(tail.upper))
    details = {
        **finite.details,
        "finite_horizon_s": T,
        "finite": finite.upper,
        "tail": tail.upper,
        "alpha": tail.alpha,
    }
    return L1Bound(upper, finite.lower, True, None, finite.intervals, details)


def validated_l1(
    A: np.ndarray,
    B: np.ndarray,
    C: np.ndarray,
    D: float = 0.0,
    *,
    horizon: float,
    for_all_t: bool = False,
) -> L1Bound:
    """:func:`~workbench.worstcase.validated.l1.l1_upper` over ``[0, horizon]``, or with
    *for_all_t* :func:`l1_infinite` over ``[0, inf)`` (*horizon* is then where its finite part
    starts)."""
    if for_all_t:
        return l1_infinite(A, B, C, D, horizon=horizon)
    return l1_upper(A, B, C, D, horizon=horizon)
