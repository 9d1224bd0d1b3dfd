r"""Validated (ball-arithmetic) l1 norms of linear impulse responses over a finite horizon.

For :math:`h(t) = C e^{A t} B` the function :func:`l1_upper` encloses

.. math::

    \|h\|_{1,[0,T]} + |D| = \int_0^T |C e^{A t} B|\, dt + |D|

between two floats that are proven bounds, computed with arb balls (python-flint). Every float
of ``A, B, C, D`` is taken as the exact rational number it represents.

The argument, step by step:

1. *Exact reduction.* States that ``B`` cannot reach or that cannot reach ``C`` in the
   sparsity graph of ``A`` are removed; the impulse response is unchanged (unreachable states
   stay zero, unobserved states never feed the observed ones).
2. *Partition.* The zero crossings of ``h`` are located in floating point (a fine grid, then
   Newton steps). They only place the cuts: nothing below depends on their accuracy.
3. *Sign proofs.* On each piece ``[a, b]`` between crossings, ``h`` is enclosed by a Taylor
   model around the midpoint :math:`m`,
   :math:`h(m + \tau) \in \sum_{k < K} C A^k v_m \tau^k / k! + R_K`,
   :math:`v_m = e^{A m} B` enclosed by :class:`_Flow` (ball exponentials at the powers of two
   of a fine dyadic grid, then a short Taylor series with a proven remainder to the point),
   :math:`|R_K| \le \|C A^K\|_1 e^{\|A\|_\infty r} \|v_m\|_\infty r^K / K!`, :math:`r = (b-a)/2`.
   A piece has a proven constant sign when that enclosure excludes 0, or when the enclosure of
   :math:`h'` excludes 0 and the point values :math:`h(a), h(b)` have the same proven sign.
   Pieces that fail are bisected; below a minimum width they are kept as *unsigned* pieces.
4. *Integrals.* Over a run of signed pieces :math:`\int_a^b |h| = |F(b) - F(a)|` exactly, with
   :math:`F(t) = C \Psi(t) B`, :math:`\Psi(t) = \int_0^t e^{As} ds`, the last entry of the
   flow of the augmented system :math:`\dot x = A x, \dot F = C x` from :math:`(B, 0)`.
   Unsigned pieces (tiny intervals around the crossings) add at most width times
   :math:`\sup |h|` to the upper bound and nothing to the lower one.

The upper bound is rounded upward to a float, the lower one downward. The result depends on the
floats of ``A, B, C, D`` and the horizon alone, so :func:`l1_upper` keeps the last
:data:`MEMO_SIZE` results and answers an exactly repeated call from them.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import scipy.linalg as sla
from flint import arb, arb_mat, ctx

PRECISION = 96  # bits of the ball arithmetic
TAYLOR_ORDER = 4
#: Norms kept by :func:`l1_upper` for exactly repeated data (the certificates of one loop at
#: several ``dbar``, or channels that coincide): the result is a function of the floats alone.
MEMO_SIZE = 256
NEGLIGIBLE = 1e-15  # share of T max|h| below which a piece is not worth a sign proof
_MEMO: OrderedDict[tuple[Any, ...], L1Bound] = OrderedDict()


@dataclass(frozen=True)
class L1Bound:
    """A proven enclosure of :math:`\\int_0^T |C e^{At} B| dt + |D|`.

    Attributes
    ----------
    upper, lower : float or None
        Proven upper and lower bounds (rounded outward); ``None`` when not certified.
    certified : bool
        True when both bounds were proven in ball arithmetic.
    reason : str or None
        Why the bound is not certified.
    intervals : int
        Number of pieces the horizon was cut into (signed and unsigned).
    details : dict
        ``states`` (kept after the exact reduction), ``signed`` and ``unsigned`` piece counts,
        ``unsigned_width`` (total width of the unsigned pieces, s), ``crossings``.
    """

    upper: float | None
    lower: float | None
    certified: bool
    reason: str | None = None
    intervals: int = 0
    details: dict[str, Any] = field(default_factory=dict)


@contextmanager
def _precision(bits: int) -> Iterator[None]:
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


def reduce_structurally(
    A: np.ndarray, B: np.ndarray, C: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Drop states unreachable from ``B`` or unobservable from ``C`` in the sparsity graph of A.

    Exact: the impulse response ``C e^{At} B`` of the reduced system is the same function (of
    every input-output pair, for several columns of ``B`` and rows of ``C``).
    """
    n = A.shape[0]
    link = A != 0  # link[i, j]: state j drives state i

    def closure(start: np.ndarray, adj: np.ndarray) -> np.ndarray:
        seen = start.copy()
        frontier = start.copy()
        while frontier.any():
            nxt = adj[:, frontier].any(axis=1) & ~seen
            seen |= nxt
            frontier = nxt
        return seen

    B2, C2 = np.asarray(B).reshape(n, -1), np.asarray(C).reshape(-1, n)
    reach = closure(np.any(B2 != 0, axis=1), link)
    observe = closure(np.any(C2 != 0, axis=0), link.T)
    keep = np.nonzero(reach & observe)[0] if n else np.zeros(0, int)
    return A[np.ix_(keep, keep)], B2[keep], C2[:, keep]


def balance(
    A: np.ndarray, B: np.ndarray, C: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(T^-1 A T, T^-1 B, C T)`` with ``T`` diagonal, powers of two (exact in floats).

    Balancing makes the infinity norms of the Taylor remainders realistic; the impulse response
    is the same function, and no rounding happens (a scaling that would round is not applied).
    """
    if A.shape[0] == 0:
        return A, B, C
    _, (scale, _) = sla.matrix_balance(A, permute=False, separate=True)
    scale = np.asarray(scale, float)
    mant, _ = np.frexp(scale)
    if not np.all(mant == 0.5):
        return A, B, C
    Ab = A / scale[:, None] * scale[None, :]
    Bb, Cb = B / scale[:, None], C * scale[None, :]
    back = (Ab * scale[:, None] / scale[None, :], Bb * scale[:, None], Cb / scale[None, :])
    if not (
        np.array_equal(back[0], A) and np.array_equal(back[1], B) and np.array_equal(back[2], C)
    ):
        return A, B, C
    return Ab, Bb, Cb


def _modal(A: np.ndarray, B: np.ndarray, C: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """Eigenvalues and residues of ``C e^{At} B`` in floats, None if the eigenvectors are poor."""
    lam, V = np.linalg.eig(A)
    if not np.all(np.isfinite(V)) or np.linalg.cond(V) > 1e8:
        return None
    res = (C @ V).ravel() * np.linalg.solve(V, B).ravel()
    return lam, res


def _modal_eval(modal: tuple[np.ndarray, np.ndarray], t: np.ndarray, order: int) -> np.ndarray:
    """``h`` (order 0), ``h'`` (1) or ``F = int_0^t h`` (-1) at the times *t*, from the modes."""
    lam, res = modal
    out = np.empty(t.size)
    for start in range(0, t.size, 65536):
        tt = t[start : start + 65536]
        e = np.exp(np.outer(tt, lam))
        if order >= 0:
            out[start : start + tt.size] = (e @ (res * lam**order)).real
        else:
            zero = lam == 0
            safe = np.where(zero, 1.0, lam)
            val = (e - 1.0) / safe
            val[:, zero] = tt[:, None]
            out[start : start + tt.size] = (val @ res).real
    return out


def float_crossings(A: np.ndarray, B: np.ndarray, C: np.ndarray, *, horizon: float) -> list[float]:
    """Zero crossings of ``C e^{At} B`` in ``(0, T)``, in floating point (they only place cuts).

    From the eigen-decomposition when its eigenvectors are well conditioned (vectorised), else
    from powers of the one-step exponential; a fine grid, then Newton steps.
    """
    eig = np.linalg.eigvals(A)
    fastest = float(np.max(np.abs(eig))) if eig.size else 1.0
    modal = _modal(A, B, C)
    per_period = 40 if modal is not None else 20 * 2 * np.pi  # Newton follows the modal grid
    n = int(min(2_000_000, max(2000, np.ceil(horizon * fastest * per_period / (2 * np.pi)))))
    step = horizon / n
    grid = np.arange(n + 1) * step
    if modal is not None:
        h = _modal_eval(modal, grid, 0)
        k = np.nonzero(np.sign(h[:-1]) * np.sign(h[1:]) < 0)[0]
        t = grid[k] + step * h[k] / (h[k] - h[k + 1])
        for _ in range(3):
            hv, dh = _modal_eval(modal, t, 0), _modal_eval(modal, t, 1)
            safe = np.where(dh == 0, 1.0, dh)
            t_new = np.where(dh == 0, t, t - hv / safe)
            t = np.clip(t_new, grid[k], grid[k + 1])
        return [float(v) for v in t]
    ad = _taylor_state(A, np.eye(A.shape[0]), step)
    # powers of ad in blocks, without accumulating a long chain of products
    block = 256
    rows = np.empty((block, A.shape[0]))
    v = B.ravel().copy()
    for j in range(block):
        rows[j] = v
        v = ad @ v
    jump = np.linalg.matrix_power(ad, block).T
    h = np.empty(n + 1)
    c = C.ravel()
    for start in range(0, n + 1, block):
        stop = min(n + 1, start + block)
        h[start:stop] = rows[: stop - start] @ c
        rows = rows @ jump
    cross = []
    for j in (int(i) for i in np.nonzero(np.sign(h[:-1]) * np.sign(h[1:]) < 0)[0]):
        x_k = _taylor_state(A, B.ravel(), step * j)
        tau = float(step * h[j] / (h[j] - h[j + 1]))
        for _ in range(3):  # Newton on h(t_k + tau), from the state at t_k
            x = _taylor_step(A, x_k, tau)
            value, slope = float(c @ x), float(c @ (A @ x))
            if slope == 0:
                break
            tau_new = tau - value / slope
            if not (0.0 <= tau_new <= step):
                break
            tau = tau_new
        cross.append(float(step * j + tau))
    return cross


def _taylor_step(A: np.ndarray, x: np.ndarray, tau: float, terms: int = 14) -> np.ndarray:
    """``e^{A tau} x`` by its Taylor series (for the short steps of the root refinement)."""
    out, term = x.copy(), x.copy()
    for k in range(1, terms):
        term = (A @ term) * (tau / k)
        out += term
    return out


def _taylor_state(A: np.ndarray, b: np.ndarray, t: float) -> np.ndarray:
    """``e^{A t} b`` in floating point (scaling and squaring of a Taylor step)."""
    norm = float(np.abs(A).sum(axis=1).max(initial=0.0)) * abs(t)
    squarings = max(0, int(np.ceil(np.log2(max(norm, 1e-300) / 0.25))))
    tau = t / 2**squarings
    E = np.eye(A.shape[0])
    term = np.eye(A.shape[0])
    for k in range(1, 14):
        term = term @ A * (tau / k)
        E = E + term
    for _ in range(squarings):
        E = E @ E
    return E @ b


def l1_float(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, D: float = 0.0, *, horizon: float
) -> float:
    """Floating-point estimate of the same l1 norm (not validated: for choosing parameters).

    Integrates exactly between the crossings of :func:`float_crossings`, with
    :math:`F(t) = C \\Psi(t) B` from the exponential of ``[[A, B], [0, 0]] t``.
    """
    A, B, C = balance(
        *reduce_structurally(
            np.atleast_2d(np.asarray(A, float)),
            np.asarray(B, float).reshape(-1, 1),
            np.asarray(C, float).reshape(1, -1),
        )
    )
    n = A.shape[0]
    if n == 0:
        return abs(float(D))
    big = np.zeros((n + 1, n + 1))
    big[:n, :n], big[:n, n] = A, B.ravel()
    unit = np.zeros(n + 1)
    unit[n] = 1.0
    cuts = np.array([0.0, *float_crossings(A, B, C, horizon=horizon), horizon])
    modal = _modal(A, B, C)
    if modal is not None:
        F = _modal_eval(modal, cuts, -1)
    else:
        F = np.array([float(C.ravel() @ _taylor_state(big, unit, t)[:n]) for t in cuts])
    return float(np.abs(np.diff(F)).sum()) + abs(float(D))


class _Flow:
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
    """

    TERMS = 5  # N: with x <= 2^-20, R <= 7e-33 ||z||, below the 96-bit ulp
    SHIFT = 20  # ||M|| h <= 2^-SHIFT

    def __init__(self, M: arb_mat, z0: arb_mat, norm: arb, horizon: float) -> None:
        self.M = M
        self.norm = norm  # proven upper bound of ||M||_inf
        self.n = z0.nrows()
        scaled = max(float(norm.upper()) * horizon * 2.0**self.SHIFT, 1.0)
        self.K = min(60, max(0, math.ceil(math.log2(scaled))))  # beyond: x >= 1, exp per point
        while self.K and math.ldexp(horizon, -self.K) < 2.0**-1000:  # keep h a normal float
            self.K -= 1
        self.h = math.ldexp(horizon, -self.K)
        self.cells = 2**self.K
        self._E: dict[int, arb_mat] = {}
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
        if z is None:
            low = k & -k
            z = self._power(low.bit_length() - 1) * self.anchor(k - low)
            self._anchor[k] = z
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
        total, term = base, base
        for j in range(1, self.TERMS):
            term = (self.M * term) * (tau / j)
            total = total + term
        N = self.TERMS
        size = max((abs(base[i, 0]) for i in range(self.n)), key=lambda v: float(v.upper()))
        power = arb(1)
        for _ in range(N):
            power *= x
        rem = float_up(power / math.factorial(N) * size / (1 - x / (N + 1)))
        z = total + arb_mat([[arb(0, rem)] for _ in range(self.n)])
        self._z[t] = z
        return z


def _inf_norm(M: arb_mat) -> arb:
    """Proven upper bound (a ball) of the row-sum norm of the ball matrix *M*."""
    rows, cols = M.nrows(), M.ncols()
    return max(
        (sum((abs(M[i, j]) for j in range(cols)), arb(0)) for i in range(rows)),
        key=lambda x: float(x.upper()),
        default=arb(0),
    )


class _Response:
    r"""Ball data of ``h(t) = C e^{At} B`` and its Taylor enclosures (cached per point).

    The states :math:`e^{At} B` come from one :class:`_Flow` of ``A``; the primitive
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
        self.a_norm = _inf_norm(self.A)
        self.flow = _Flow(self.A, self.B, self.a_norm, horizon)
        big = np.zeros((n + 1, n + 1))
        big[:n, :n] = A
        big[n, :n] = C.ravel()
        M = arb_mat([[float(v) for v in row] for row in big])
        z0 = arb_mat([[float(v)] for v in B.ravel()] + [[0.0]])
        self.integral = _Flow(M, z0, _inf_norm(M), horizon)

    def state(self, t: float) -> arb_mat:
        """Ball enclosure of ``e^{A t} B``."""
        return self.flow.at(t)

    def value(self, t: float, order: int = 0) -> arb:
        """Ball enclosure of the *order*-th derivative of ``h`` at the point *t*."""
        return (self.rows[order] * self.state(t))[0, 0]

    def enclose(self, a: float, b: float, order: int = 0) -> arb:
        """Ball containing ``h^{(order)}(t)`` for every ``t`` in ``[a, b]``."""
        m = 0.5 * (a + b)
        r = math.nextafter(max(m - a, b - m), math.inf)
        v = self.state(m)
        tau = arb(0, r)
        coeffs = [(self.rows[order + k] * v)[0, 0] for k in range(TAYLOR_ORDER)]
        total, power = arb(0), arb(1)
        for k in range(TAYLOR_ORDER):  # arb ** int gives nan on balls around 0: multiply
            total += coeffs[k] * power / math.factorial(k)
            power *= tau
        vnorm = max((abs(v[i, 0]) for i in range(self.n)), key=lambda x: float(x.upper()))
        rem = (
            self.row_norm[order + TAYLOR_ORDER]
            * (self.a_norm * arb(r)).exp()
            * vnorm
            * abs(power)
            / math.factorial(TAYLOR_ORDER)
        )
        return total + arb(0, float_up(rem))

    def primitive(self, t: float) -> arb:
        """Ball enclosure of ``F(t) = int_0^t h``."""
        return self.integral.at(t)[self.n, 0]


def _sign(x: arb) -> int:
    return 1 if x > 0 else (-1 if x < 0 else 0)


def negligible_size(A: np.ndarray, B: np.ndarray, C: np.ndarray, horizon: float) -> float:
    """A piece's contribution (width times the bound on ``|h|``) below which no sign is proven.

    :data:`NEGLIGIBLE` times ``T`` times the largest ``|C e^{At} B|`` on a float grid. The
    piece then counts as unsigned, its whole contribution added to the upper bound, so the
    bound stays proven and grows by less than ``max_pieces`` times this size; only the work
    depends on the float grid. It spares the sign proofs in a decayed tail, where ``|h|`` is
    far below the enclosures' radius and the pieces would otherwise shrink to rounding widths.
    """
    steps = 512
    ad = sla.expm(A * (horizon / steps))
    v, c = B.ravel().astype(float), C.ravel()
    top = abs(float(c @ v))
    for _ in range(steps):
        v = ad @ v
        top = max(top, abs(float(c @ v)))
    return NEGLIGIBLE * top * horizon if math.isfinite(top) else 0.0


def _pieces(
    resp: _Response,
    a: float,
    b: float,
    min_width: float,
    budget: list[int],
    negligible: float = 0.0,
) -> list[tuple[float, float, int, arb]]:
    """Cut ``[a, b]`` into pieces ``(a, b, sign, enclosure)``; sign 0 marks an unsigned piece.

    A piece is cut until its sign is proven, it is narrower than *min_width*, the *budget* is
    spent, or its contribution ``(b - a) sup|h|`` is at most *negligible*
    (:func:`negligible_size`).
    """
    out: list[tuple[float, float, int, arb]] = []
    stack = [(a, b)]
    while stack:
        lo, hi = stack.pop()
        budget[0] -= 1
        enc = resp.enclose(lo, hi)
        s = _sign(enc)
        if s == 0:
            s_lo, s_hi = _sign(resp.value(lo)), _sign(resp.value(hi))
            if s_lo != 0 and s_lo == s_hi and _sign(resp.enclose(lo, hi, order=1)) != 0:
                s = s_lo
        small = s == 0 and (hi - lo) * float(enc.abs_upper()) <= negligible
        if s != 0 or small or hi - lo <= min_width or budget[0] <= 0:
            out.append((lo, hi, s, enc))
            continue
        mid = 0.5 * (lo + hi)
        stack.append((mid, hi))
        stack.append((lo, mid))
    return out


def l1_upper(
    A: np.ndarray,
    B: np.ndarray,
    C: np.ndarray,
    D: float = 0.0,
    *,
    horizon: float,
    max_pieces: int = 200_000,
) -> L1Bound:
    """Proven bounds of :math:`\\int_0^T |C e^{At} B| dt + |D|` (single input, single output).

    Parameters
    ----------
    A, B, C : numpy.ndarray
        ``n x n``, ``n x 1`` (or length n) and ``1 x n`` (or length n) state-space data.
    D : float
        Feed-through.
    horizon : float
        ``T`` in seconds (> 0).
    max_pieces : int
        Work limit; beyond it the bound is returned uncertified.

    Returns
    -------
    L1Bound
        ``upper`` (rounded up) and ``lower`` (rounded down), both proven, or ``None`` with a
        reason.
    """
    A = np.atleast_2d(np.asarray(A, float))
    B = np.asarray(B, float).reshape(-1, 1)
    C = np.asarray(C, float).reshape(1, -1)
    D = float(D)
    if not (math.isfinite(horizon) and horizon > 0):
        return L1Bound(None, None, False, f"horizon must be a finite number > 0, got {horizon}")
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B)) and np.all(np.isfinite(C))):
        return L1Bound(None, None, False, "A, B or C has a non-finite entry")
    if not math.isfinite(D):
        return L1Bound(None, None, False, "D is not finite")
    key = (
        A.shape,
        A.tobytes(),
        B.tobytes(),
        C.tobytes(),
        D,
        float(horizon),
        max_pieces,
        PRECISION,
        TAYLOR_ORDER,
        NEGLIGIBLE,
    )
    got = _MEMO.get(key)
    if got is None:
        got = _l1_upper(A, B, C, D, horizon=float(horizon), max_pieces=max_pieces)
        _MEMO[key] = got
        while len(_MEMO) > MEMO_SIZE:
            _MEMO.popitem(last=False)
    else:
        _MEMO.move_to_end(key)
    return replace(got, details=dict(got.details))


def _l1_upper(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, D: float, *, horizon: float, max_pieces: int
) -> L1Bound:
    """:func:`l1_upper` of checked float data (not memoised)."""
    A, B, C = balance(*reduce_structurally(A, B, C))
    n = A.shape[0]
    if n == 0:
        return L1Bound(abs(D), abs(D), True, None, 0, {"states": 0})
    cross = [t for t in float_crossings(A, B, C, horizon=horizon) if 0 < t < horizon]
    with _precision(PRECISION):
        resp = _Response(A, B, C, horizon)
        spacing = horizon / max(1, len(cross) + 1)
        # a short unsigned interval around every crossing (and t = 0), wide enough for the
        # values at its ends to have proven signs
        cuts: list[tuple[float, float]] = []
        for t in [0.0, *cross]:
            if t == 0.0 and _sign(resp.value(0.0)) != 0:
                continue  # h(0) != 0: no crossing at the start
            delta = 1e-10 * max(1.0, horizon)
            while delta < 1e-3 * spacing:
                lo, hi = max(0.0, t - delta), min(horizon, t + delta)
                if (lo == 0.0 or _sign(resp.value(lo)) != 0) and _sign(resp.value(hi)) != 0:
                    break
                delta *= 10
            cuts.append((max(0.0, t - delta), min(horizon, t + delta)))
        merged: list[tuple[float, float]] = []
        for lo, hi in cuts:
            if merged and lo <= merged[-1][1]:
                merged[-1] = (merged[-1][0], max(hi, merged[-1][1]))
            else:
                merged.append((lo, hi))
        min_width = 1e-13 * horizon
        negligible = negligible_size(A, B, C, horizon)
        budget = [max_pieces]
        pieces: list[tuple[float, float, int, arb | None]] = []
        if not merged or merged[0][0] > 0.0:
            first = merged[0][0] if merged else horizon
            pieces.extend(_pieces(resp, 0.0, first, min_width, budget, negligible))
        for j, (lo, hi) in enumerate(merged):
            pieces.append((lo, hi, 0, None))
            nxt = merged[j + 1][0] if j + 1 < len(merged) else horizon
            if nxt > hi:
                pieces.extend(_pieces(resp, hi, nxt, min_width, budget, negligible))
        if budget[0] <= 0:
            return L1Bound(
                None, None, False, f"more than {max_pieces} pieces needed", len(pieces), {}
            )
        upper, lower = arb(0), arb(0)
        unsigned_width = 0.0
        signed = unsigned = 0
        k = 0
        while k < len(pieces):
            lo, hi, s, enc = pieces[k]
            if s == 0:
                sup = resp.enclose(lo, hi) if enc is None else enc
                width = arb(hi) - arb(lo)
                upper += width * sup.abs_upper()
                unsigned_width += hi - lo
                unsigned += 1
                k += 1
                continue
            end = k
            while end + 1 < len(pieces) and pieces[end + 1][2] == s:
                end += 1
            integral = abs(resp.primitive(pieces[end][1]) - resp.primitive(lo))
            upper += integral.abs_upper()
            lower += integral.abs_lower()
            signed += end - k + 1
            k = end + 1
        upper += abs(arb(D))
        lower += abs(arb(D))
        if not (upper.is_finite() and lower.is_finite()):
            return L1Bound(None, None, False, "ball arithmetic overflowed", len(pieces), {})
        return L1Bound(
            upper=float_up(upper),
            lower=max(0.0, float_down(lower)),
            certified=True,
            reason=None,
            intervals=len(pieces),
            details={
                "states": n,
                "signed": signed,
                "unsigned": unsigned,
                "unsigned_width": unsigned_width,
                "crossings": len(cross),
            },
        )


def l1_upper_channels(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray | None = None, *, horizon: float
) -> list[list[L1Bound]]:
    """:func:`l1_upper` of every output-input pair: ``result[i][j]`` for output i, input j."""
    B = np.asarray(B, float)
    C = np.atleast_2d(np.asarray(C, float))
    B = B.reshape(-1, 1) if B.ndim == 1 else B
    Dm = np.zeros((C.shape[0], B.shape[1])) if D is None else np.atleast_2d(np.asarray(D, float))
    return [
        [l1_upper(A, B[:, j], C[i], float(Dm[i, j]), horizon=horizon) for j in range(B.shape[1])]
        for i in range(C.shape[0])
    ]
