r"""The sector bound of the smooth sliding-mode compensator, once, in floats and in balls.

Both the ``fixed_smc`` small gain and the adaptive excursion map write the compensator as
:math:`-\eta\tanh(a s) = -c\eta a\,s + r(s)` and need

.. math::

    \rho(S) = \max_{|s| \le S} |c\eta a\,s - \eta\tanh(a s)|
            = \eta \max_{0 \le x \le aS} |c x - \tanh x| \qquad (\eta \ge 0,\ a > 0).

With :math:`g(x) = c x - \tanh x` (odd, :math:`g(0) = 0`),
:math:`g'(x) = c - \operatorname{sech}^2 x` is negative below and positive above the one
critical point
:math:`x_c = \operatorname{atanh}\sqrt{1 - c}` (for :math:`0 < c < 1`; for :math:`c = 0` and
:math:`c \ge 1`, :math:`|g|` is monotone on :math:`[0, \infty)`), so the maximum is at
:math:`x = aS` or, when :math:`x_c < aS`, at :math:`x_c`. :func:`rho_float` and
:func:`rho_ball` evaluate those same points, in double precision and in arb balls.
"""

from __future__ import annotations

import math
from fractions import Fraction
from typing import Any

from flint import arb, fmpq

__all__ = ["ball", "critical_point", "rho_ball", "rho_float"]


def ball(x: Any) -> arb:
    """*x* (an arb, an exact Fraction or a float, taken as the number it is) as an arb ball."""
    if isinstance(x, arb):
        return x
    if isinstance(x, Fraction):
        return arb(fmpq(x.numerator, x.denominator))
    return arb(float(x))


def critical_point(c: float) -> float:
    """:math:`x_c = \\operatorname{atanh}\\sqrt{1 - c}`, where ``|c x - tanh x|`` peaks.

    For ``0 < c < 1``: there ``sech^2 x_c = c``, the zero of the derivative.
    """
    return math.atanh(math.sqrt(1 - c))


def rho_float(S: float, c: float, eta: float, a: float) -> float:
    """``max_{|s| <= S} |c eta a s - eta tanh(a s)|`` in floating point (no rounding bound)."""
    X = a * S
    vals = [abs(c * X - math.tanh(X))]
    if 0 < c < 1:
        xs = critical_point(c)
        if xs < X:
            vals.append(abs(c * xs - math.tanh(xs)))
    return eta * max(vals)


def rho_ball(S: arb, c: Any, eta: Any, a: Any) -> arb:
    """A ball containing ``rho(S)`` (an upper bound when the critical point touches ``a S``).

    ``c``, ``eta`` and ``a`` are floats or Fractions, each taken exactly.
    """
    cb, eb, ab = ball(c), ball(eta), ball(a)
    X = ab * S
    best = abs(cb * X - X.tanh())
    if 0 < c < 1:
        xs = (1 - cb).sqrt().atanh()
        if not xs >= X:  # the critical point may lie inside [0, X]: include it
            best = best.max(abs(cb * xs - xs.tanh()))
    return eb * best
