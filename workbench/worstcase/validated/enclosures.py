r"""Ball (arb) enclosures of linear flows and impulse responses, and outward rounding.

The machinery under :func:`workbench.worstcase.validated.l1.l1_upper`: :class:`Flow` encloses
:math:`e^{Mt} z_0` at any point of ``[0, T]``, :class:`Response` the response
:math:`h = C e^{At} B`, its derivatives over an interval and its primitive; :func:`float_up` and
:func:`float_down` round a ball outward to floats. Every float given is taken as the exact
rational number it represents.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np
from flint import arb, arb_mat, ctx

from workbench.runtime.lru import kept

PRECISION = 96  # bits of the ball arithmetic
#: Terms of the Taylor enclosure of ``h`` over a piece (:meth:`Response.enclose`). Each costs
#: one more row of a product that is computed anyway, while the point states it expands around
#: (:meth:`Flow.at`, several ball products each) are most of a partition's time; with more terms
#: a piece proves its sign at a larger width, so fewer pieces are cut. Measured against 4
#: (alternating runs): the truth plant's certificates (its 117.7 rad/s mode) 1.4 times faster
#: (``mrac_smc`` 23.6-23.9 s -> 16.2-17.6 s, ``fixed_smc`` 3.2 -> 1.9-2.4 s), the design
#: plant's and ``workbench design`` within the runs' spread; the paper study's bounds the same
#: to the last bit, the redesign's box bound 6e-13 relative lower (other pieces, so other
#: unsigned slivers around the crossings and in the decayed tail).
TAYLOR_ORDER = 12

#: Shared ball data kept per process, most recently used last: the state flows of
#: :class:`Response` by (reduced ``A``, ``B``, horizon, precision), and the ball exponentials
#: of :class:`Flow` by (matrix, grid step, precision). Each is a function of those numbers
#: alone, so the channels of one model that share a (reduced) state matrix and input column
#: compute them once and get the same balls they would compute alone.
KEPT_FLOWS = 16
KEPT_POWERS = 32
_FLOWS: OrderedDict[tuple[Any, ...], Flow] = OrderedDict()
_POWERS: OrderedDict[tuple[Any, ...], dict[int, arb_mat]] = OrderedDict()


@contextmanager
def working_precision(bits: int) -> Iterator[None]:
    old = ctx.prec
    ctx.prec = bits
    try:
        yield
    finally:
        ctx.prec = old


def float_up(x: arb) -> float:
    """The smallest float found that is proven ``>=`` every point of the ball *x* (inf if none)."""
    if not x.is_finite():
        return math.inf
    f = float(x.upper().mid()) + float(x.rad())
    if not math.isfinite(f):
        return math.inf
    while not arb(f) >= x:
        f = math.nextafter(f, math.inf)
    return f


def float_down(x: arb) -> float:
    """A float proven ``<=`` every point of the ball *x* (-inf if none)."""
    if not x.is_finite():
        return -math.inf
    f = float(x.lower().mid()) - float(x.rad())
    if not math.isfinite(f):
        return -math.inf
    while not arb(f) <= x:
        f = math.nextafter(f, -math.inf)
    return f


class Flow:
    r"""Ball enclosures of :math:`z(t) = e^{M t} z_0` at any float ``t`` in ``[0, T]``.

    The exponential is taken once per power of two, :math:`E_j = e^{M h 2^j}` with
    :math:`h = T 2^{-K}` (an exact float) so small that :math:`\|M\|_\infty h \le 2^{-20}`.
    The *anchor* :math:`z(k h) = E_{j_1} \cdots E_{j_p} z_0` (the bits of ``k``; exponentials
    of multiples of one matrix commute) is one ball product from the anchor with the lowest bit
    of ``k`` cleared, and is cached. Between anchors,
    :math:`z(k h + \tau) = \sum_{j < N} (\tau M)^j z(k h) / j! + R` with
    :math:`\tau = t - k h` as a ball and, for :math:`x = \|M\|_\infty |\tau| < 1`,
    :math:`\|R\|_\infty \le x^N / N! \cdot \|z(k h)\|_\infty / (1 - x / (N + 1))`
    (as :math:`j! \ge N! (N + 1)^{j - N}`), added as a ball to every entry. A point costs a few
    ball matrix-vector products instead of a ball exponential and stays a proven enclosure;
    a point outside ``[0, T]`` gets its exponential directly.

    *key*, when given, names ``M`` exactly (its floats): flows of the same matrix on the same
    grid then share the exponentials :math:`E_j` (:data:`_POWERS`).
    """

    TERMS = 5  # N: with x <= 2^-20, R <= 7e-33 ||z||, below the 96-bit ulp
    SHIFT = 20  # ||M|| h <= 2^-SHIFT

    def __init__(
        self, M: arb_mat, z0: arb_mat, norm: arb, horizon: float, key: bytes | None = None
    ) -> None:
        self.M = M
        self.norm = norm  # proven upper bound of ||M||_inf
        self.n = z0.nrows()
        scaled = max(float(norm.upper()) * horizon * 2.0**self.SHIFT, 1.0)
        self.K = min(60, max(0, math.ceil(math.log2(scaled))))  # beyond: x >= 1, exp per point
        while self.K and math.ldexp(horizon, -self.K) < 2.0**-1000:  # keep h a normal float
            self.K -= 1
        self.h = math.ldexp(horizon, -self.K)
        self.cells = 2**self.K
        self._E: dict[int, arb_mat] = (
            {} if key is None else kept(_POWERS, (key, self.h, ctx.prec), dict, KEPT_POWERS)
        )
        self._anchor: dict[int, arb_mat] = {0: z0}
        self._z: dict[float, arb_mat] = {}
        self.z0 = z0

    def _power(self, j: int) -> arb_mat:
        E = self._E.get(j)
        if E is None:
            E = (self.M * arb(math.ldexp(self.h, j))).exp()
            self._E[j] = E
        return E

    def anchor(self, k: int) -> arb_mat:
        """Enclosure of ``z(k h)``, ``0 <= k <= 2^K``."""
        z = self._anchor.get(k)
        if z is not None:
            return z
        chain = []  # k, then k with its lowest bits cleared one by one, down to a cached anchor
        while z is None:
            chain.append(k)
            k -= k & -k
            z = self._anchor.get(k)
        powers, anchors = self._E, self._anchor
        for k in reversed(chain):  # z(k) = E_(lowest bit of k) z(k - lowest bit)
            j = (k & -k).bit_length() - 1
            E = powers.get(j)
            z = (self._power(j) if E is None else E) * z
            anchors[k] = z
        return z

    def at(self, t: float) -> arb_mat:
        """Enclosure of ``z(t)`` (cached per point)."""
        z = self._z.get(t)
        if z is not None:
            return z
        k = min(self.cells, max(0, math.floor(t / self.h)))
        tau = arb(t) - arb(k) * arb(self.h)  # exact where it fits, else a ball: still sound
        x = self.norm * abs(tau)
        if not (x.is_finite() and x < 1):  # t outside [0, T]: one exponential, directly
            z = (self.M * arb(t)).exp() * self.z0
            self._z[t] = z
            return z
        base = self.anchor(k)
        M = self.M
        total, term = base, base
        for j in range(1, self.TERMS):
            term = (M * term) * (tau / j)
            total = total + term
        N = self.TERMS
        size = largest_abs(base)
        power = arb(1)
        for _ in range(N):
            power *= x
        rem = float_up(power / math.factorial(N) * size / (1 - x / (N + 1)))
        z = total + arb_mat(self.n, 1, [arb(0, rem)] * self.n)
        self._z[t] = z
        return z


def largest_abs(v: arb_mat) -> arb:
    """``|v_i|`` (a ball) of the entry of *v* whose ball reaches highest (the first such)."""
    entries = v.entries()
    best = entries[0]
    top = float(best.abs_upper())  # the upper end of |v_i|, as float(abs(v_i).upper())
    for e in entries[1:]:
        u = float(e.abs_upper())
        if u > top:
            best, top = e, u
    return abs(best)


def _matrix_key(M: np.ndarray) -> bytes:
    """The exact floats of *M* with its shape, as bytes (a cache key)."""
    M = np.ascontiguousarray(M, dtype=float)
    return repr(M.shape).encode() + M.tobytes()


def inf_norm(M: arb_mat) -> arb:
    """Proven upper bound (a ball) of the row-sum norm of the ball matrix *M*."""
    rows, cols = M.nrows(), M.ncols()
    return max(
        (sum((abs(M[i, j]) for j in range(cols)), arb(0)) for i in range(rows)),
        key=lambda x: float(x.upper()),
        default=arb(0),
    )


class Response:
    r"""Ball data of ``h(t) = C e^{At} B`` and its Taylor enclosures (cached per point).

    The states :math:`e^{At} B` come from one :class:`Flow` of ``A``, shared with every
    response of the same ``A``, ``B``, horizon and precision (:data:`_FLOWS`); the primitive
    :math:`F(t) = C \Psi(t) B` from a second flow, of the augmented system
    :math:`\dot x = A x,\ \dot F = C x` (matrix ``[[A, 0], [C, 0]]`` from ``(B, 0)``), whose
    last entry is exactly :math:`\int_0^t C e^{As} B ds`.
    """

    def __init__(self, A: np.ndarray, B: np.ndarray, C: np.ndarray, horizon: float) -> None:
        n = A.shape[0]
        self.n = n
        self.A = arb_mat([[float(v) for v in row] for row in A])
        self.B = arb_mat([[float(v)] for v in B.ravel()])
        c = arb_mat([[float(v) for v in C.ravel()]])
        self.rows = [c]
        for _ in range(TAYLOR_ORDER + 1):
            self.rows.append(self.rows[-1] * self.A)
        self.row_norm = [sum((abs(r[0, j]) for j in range(n)), arb(0)) for r in self.rows]
        # the rows C A^(order + k), k < TAYLOR_ORDER, stacked: one product per enclosure
        self.stacked = [
            arb_mat([[r[0, j] for j in range(n)] for r in self.rows[order : order + TAYLOR_ORDER]])
            for order in range(2)
        ]
        self._vnorm: dict[float, arb] = {}
        self._values: dict[tuple[float, int], arb] = {}
        self._growth: dict[float, arb] = {}  # e^(||A|| r) by half-width r
        self.a_norm = inf_norm(self.A)
        akey = _matrix_key(A)
        self.flow = kept(
            _FLOWS,
            (akey, _matrix_key(B.reshape(-1, 1)), float(horizon), ctx.prec),
            lambda: Flow(self.A, self.B, self.a_norm, horizon, key=akey),
            KEPT_FLOWS,
        )
        big = np.zeros((n + 1, n + 1))
        big[:n, :n] = A
        big[n, :n] = C.ravel()
        M = arb_mat([[float(v) for v in row] for row in big])
        z0 = arb_mat([[float(v)] for v in B.ravel()] + [[0.0]])
        self.integral = Flow(M, z0, inf_norm(M), horizon, key=_matrix_key(big))

    def state(self, t: float) -> arb_mat:
        """Ball enclosure of ``e^{A t} B``."""
        return self.flow.at(t)

    def value(self, t: float, order: int = 0) -> arb:
        """Ball enclosure of the *order*-th derivative of ``h`` at the point *t* (cached)."""
        got = self._values.get((t, order))
        if got is None:
            got = self._values[(t, order)] = (self.rows[order] * self.state(t))[0, 0]
        return got

    def enclose(self, a: float, b: float, order: int = 0) -> arb:
        """Ball containing ``h^{(order)}(t)`` for every ``t`` in ``[a, b]``."""
        m = 0.5 * (a + b)
        r = math.nextafter(max(m - a, b - m), math.inf)
        v = self.state(m)
        tau = arb(0, r)
        coeffs = (
            (self.stacked[order] * v).entries()
            if order < len(self.stacked)
            else [(self.rows[order + k] * v)[0, 0] for k in range(TAYLOR_ORDER)]
        )
        total, power = arb(0), arb(1)
        for k in range(TAYLOR_ORDER):  # arb ** int gives nan on balls around 0: multiply
            total += coeffs[k] * power / math.factorial(k)
            power *= tau
        vnorm = self._vnorm.get(m)
        if vnorm is None:
            vnorm = self._vnorm[m] = largest_abs(v)
        growth = self._growth.get(r)
        if growth is None:
            growth = self._growth[r] = (self.a_norm * arb(r)).exp()
        rem = (
            self.row_norm[order + TAYLOR_ORDER]
            * growth
            * vnorm
            * abs(power)
            / math.factorial(TAYLOR_ORDER)
        )
        return total + arb(0, float_up(rem))

    def primitive(self, t: float) -> arb:
        """Ball enclosure of ``F(t) = int_0^t h``."""
        return self.integral.at(t)[self.n, 0]


def ball_sign(x: arb) -> int:
    return 1 if x > 0 else (-1 if x < 0 else 0)
