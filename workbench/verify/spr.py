r"""Strict positive realness decided exactly in the frequency domain.

For :math:`G = N/D` (real coefficients, :math:`\deg N \le \deg D`),
:math:`\operatorname{Re} G(j\omega) = E(\omega^2)/|D(j\omega)|^2` with the even part
:math:`E(\omega^2) = \operatorname{Re}[N(j\omega) D(-j\omega)]`. ``G`` is SPR
(Ioannou & Sun, Lemma 3.5.3 with the strictly proper case of Definition 3.5.2) iff

1. :math:`D` is Hurwitz;
2. :math:`E(x) > 0` for every :math:`x \ge 0` (:math:`\operatorname{Re} G(j\omega) > 0`);
3. relative degree 0: :math:`G(\infty) > 0`; relative degree 1:
   :math:`\lim_{\omega\to\infty} \omega^2 \operatorname{Re} G(j\omega) > 0`, i.e. the coefficient
   of :math:`x^{n-1}` in :math:`E` is positive; relative degree :math:`\ge 2`: never SPR.

Condition 2 is decided by a Sturm sequence over the rationals: every float coefficient is
converted to the exact fraction it represents, so the count of roots of :math:`E` in
:math:`[0, \infty)` is exact for the coefficients given. Positive realness (PR) is decided the
same way with multiplicities (Yun's square-free factorisation): :math:`E \ge 0` on
:math:`[0, \infty)` iff :math:`E(0) \ge 0`, its leading coefficient is positive (or ``E = 0``)
and every positive root of odd multiplicity is absent; poles on the imaginary axis must be
simple with positive real residues.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np

from workbench.errors import ParameterError

Poly = list[Fraction]  # highest power first


@dataclass(frozen=True)
class SprResult:
    """Outcome of :func:`spr_test`: ``spr`` and ``pr`` with the conditions that decided them."""

    spr: bool
    pr: bool
    hurwitz: bool
    re_positive: bool
    high_frequency: float | None
    relative_degree: int
    even_part: tuple[float, ...]
    positive_roots_w: tuple[float, ...]
    min_re_grid: float
    reason: str

    def to_dict(self) -> dict[str, Any]:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def _frac(coeffs: Any) -> Poly:
    out = [Fraction(float(c)) for c in np.atleast_1d(np.asarray(coeffs, float))]
    while len(out) > 1 and out[0] == 0:
        out.pop(0)
    return out


def _trim(p: Poly) -> Poly:
    while len(p) > 1 and p[0] == 0:
        p = p[1:]
    return p or [Fraction(0)]


def _eval(p: Poly, x: Fraction) -> Fraction:
    acc = Fraction(0)
    for c in p:
        acc = acc * x + c
    return acc


def _deriv(p: Poly) -> Poly:
    n = len(p) - 1
    return _trim([c * (n - i) for i, c in enumerate(p[:-1])]) if n > 0 else [Fraction(0)]


def _divmod(a: Poly, b: Poly) -> tuple[Poly, Poly]:
    a, b = _trim(list(a)), _trim(list(b))
    if len(a) < len(b):
        return [Fraction(0)], a
    q = [Fraction(0)] * (len(a) - len(b) + 1)
    r = list(a)
    for i in range(len(q)):
        q[i] = r[i] / b[0]
        for j, bj in enumerate(b):
            r[i + j] -= q[i] * bj
    rem = _trim(r[len(q) :]) if len(r) > len(q) else [Fraction(0)]
    return q, rem


def _is_zero(p: Poly) -> bool:
    return all(c == 0 for c in p)


def _gcd(a: Poly, b: Poly) -> Poly:
    while not _is_zero(b):
        a, b = b, _divmod(a, b)[1]
    return [c / a[0] for c in a]


def _sign_changes(values: list[Fraction]) -> int:
    signs = [v > 0 for v in values if v != 0]
    return sum(1 for u, v in zip(signs, signs[1:], strict=False) if u != v)


def count_roots_positive(p: Poly) -> int:
    """Number of distinct real roots of *p* in the open interval (0, inf), exactly (Sturm)."""
    p = _trim(p)
    if len(p) <= 1:
        return 0
    seq = [p, _deriv(p)]
    while not _is_zero(seq[-1]) and len(seq[-1]) > 1:
        rem = _divmod(seq[-2], seq[-1])[1]
        if _is_zero(rem):
            break
        seq.append([-c for c in rem])
    at_zero = [_eval(q, Fraction(0)) for q in seq]
    at_inf = [q[0] for q in seq]
    return _sign_changes(at_zero) - _sign_changes(at_inf)


def _odd_multiplicity_part(p: Poly) -> Poly:
    """Product of the square-free factors of odd multiplicity (Yun's algorithm)."""
    p = [c / p[0] for c in _trim(p)]
    if len(p) <= 1:
        return [Fraction(1)]
    a = _gcd(p, _deriv(p))
    b = _divmod(p, a)[0]
    c = _divmod(_deriv(p), a)[0]
    d = _trim([ci - di for ci, di in zip(_pad(c, len(b)), _pad(_deriv(b), len(b)), strict=True)])
    odd: Poly = [Fraction(1)]
    i = 1
    while len(b) > 1:
        a = _gcd(b, d)
        if i % 2 == 1:
            odd = _mul(odd, _divmod(b, a)[0])
        b = _divmod(b, a)[0]
        c = _divmod(d, a)[0]
        d = _trim(
            [ci - di for ci, di in zip(_pad(c, len(b)), _pad(_deriv(b), len(b)), strict=True)]
        )
        i += 1
    return odd


def _pad(p: Poly, n: int) -> Poly:
    return [Fraction(0)] * (n - len(p)) + list(p)


def _mul(a: Poly, b: Poly) -> Poly:
    out = [Fraction(0)] * (len(a) + len(b) - 1)
    for i, x in enumerate(a):
        for j, y in enumerate(b):
            out[i + j] += x * y
    return out


def even_part(num: Poly, den: Poly) -> Poly:
    r"""Coefficients of E(x), where E(w^2) = Re[N(jw) D(-jw)] (highest power first)."""

    def jw(p: Poly, sign: int) -> tuple[dict[int, Fraction], dict[int, Fraction]]:
        re: dict[int, Fraction] = {}
        im: dict[int, Fraction] = {}
        n = len(p) - 1
        for i, c in enumerate(p):
            k = n - i  # (sign j w)^k = sign^k j^k w^k
            unit = [1, 1j, -1, -1j][k % 4] * (sign**k)
            if unit.real != 0:
                re[k] = re.get(k, Fraction(0)) + c * int(unit.real)
            else:
                im[k] = im.get(k, Fraction(0)) + c * int(unit.imag)
        return re, im

    nr, ni = jw(num, 1)
    dr, di = jw(den, -1)
    prod: dict[int, Fraction] = {}
    for a, x in nr.items():
        for b, y in dr.items():
            prod[a + b] = prod.get(a + b, Fraction(0)) + x * y
    for a, x in ni.items():
        for b, y in di.items():
            prod[a + b] = prod.get(a + b, Fraction(0)) - x * y
    top = max((k for k, v in prod.items() if v != 0), default=0) // 2
    return _trim([prod.get(2 * k, Fraction(0)) for k in range(top, -1, -1)])


def _imag_axis_poles_ok(num: np.ndarray, den: np.ndarray, roots: np.ndarray, tol: float) -> bool:
    on_axis = roots[np.abs(roots.real) <= tol]
    if len(on_axis) == 0:
        return True
    for r in on_axis:
        if np.sum(np.abs(roots - r) <= 1e3 * tol) > 1:
            return False  # repeated pole on the imaginary axis
        residue = complex(np.polyval(num, r) / np.polyval(np.polyder(den), r))
        if abs(residue.imag) > 1e-8 * max(1.0, abs(residue)) or residue.real <= 0:
            return False
    return True


def spr_test(num: Any, den: Any, *, grid_points: int = 2000) -> SprResult:
    r"""Decide whether :math:`G(s) = N(s)/D(s)` is SPR (and PR) exactly.

    Parameters
    ----------
    num, den : sequence of float
        Coefficients, highest power first; ``den`` non-zero, ``deg num <= deg den``.
    grid_points : int
        Size of a log-spaced frequency grid used only as a reported cross-check.

    Returns
    -------
    SprResult
        ``spr``/``pr`` decided by the exact conditions of the module docstring; ``min_re_grid``
        is the smallest :math:`\operatorname{Re} G(j\omega)` on the grid (not used to decide).
    """
    N, D = _frac(num), _frac(den)
    if _is_zero(D):
        raise ParameterError("den must be a non-zero polynomial, got all zeros")
    if len(N) > len(D):
        raise ParameterError(
            f"G must be proper (deg num <= deg den), got degrees {len(N) - 1} > {len(D) - 1}"
        )
    if D[0] < 0:
        N, D = [-c for c in N], [-c for c in D]
    rel = len(D) - len(N) if not _is_zero(N) else 0
    dn, nn = np.array([float(c) for c in D]), np.array([float(c) for c in N])
    roots = np.roots(dn) if len(dn) > 1 else np.array([])
    hurwitz = bool(np.all(roots.real < 0)) and _routh_hurwitz(D)
    E = even_part(N, D)
    zero_E = _is_zero(E)
    e0 = E[-1]
    n_pos = count_roots_positive(E) if not zero_E else 0
    re_positive = (not zero_E) and e0 > 0 and n_pos == 0 and E[0] > 0
    n = len(D) - 1
    hf: Fraction | None
    if rel == 0:
        hf = N[0] / D[0]
    elif rel == 1:
        hf = (E[-n] if len(E) >= n else Fraction(0)) / (D[0] * D[0])
    else:
        hf = None
    spr = hurwitz and re_positive and rel <= 1 and hf is not None and hf > 0
    if spr:  # SPR implies PR; skip the square-free factorisation
        nonneg = True
    else:
        odd = _odd_multiplicity_part(E) if not zero_E else [Fraction(1)]
        nonneg = zero_E or (e0 >= 0 and E[0] > 0 and count_roots_positive(odd) == 0)
    closed = bool(np.all(roots.real <= 1e-12))
    pr = rel <= 1 and nonneg and closed and _imag_axis_poles_ok(nn, dn, roots, 1e-9)
    w = np.logspace(-3, 4, max(grid_points, 1))
    with np.errstate(divide="ignore", invalid="ignore"):
        vals = np.polyval(nn, 1j * w) / np.polyval(dn, 1j * w)
    finite = np.isfinite(vals)
    min_re = float(np.min(vals[finite].real)) if grid_points and np.any(finite) else float("nan")
    pos_roots = _positive_roots_w(E) if not zero_E else ()
    if spr:
        reason = "SPR: D Hurwitz, Re G(jw) > 0 for all w (exact), high-frequency condition > 0"
    elif not hurwitz:
        reason = "not SPR: D(s) is not Hurwitz"
    elif rel > 1:
        reason = f"not SPR: relative degree {rel} > 1"
    elif not re_positive:
        reason = "not SPR: Re G(jw) <= 0 at some w (exact root count of the even part)"
    else:
        reason = "not SPR: lim w^2 Re G(jw) = 0 (strictly proper high-frequency condition fails)"
    return SprResult(
        spr=bool(spr),
        pr=bool(pr),
        hurwitz=hurwitz,
        re_positive=bool(re_positive),
        high_frequency=None if hf is None else float(hf),
        relative_degree=rel,
        even_part=tuple(float(c) for c in E),
        positive_roots_w=pos_roots,
        min_re_grid=min_re,
        reason=reason,
    )


def _positive_roots_w(E: Poly) -> tuple[float, ...]:
    if len(E) <= 1:
        return ()
    xs = np.roots([float(c) for c in E])
    real = xs[(np.abs(xs.imag) <= 1e-9 * np.maximum(1.0, np.abs(xs))) & (xs.real > 0)].real
    return tuple(sorted(float(np.sqrt(x)) for x in real))


def _routh_hurwitz(D: Poly) -> bool:
    """Exact Routh test over the rationals: all roots of D in the open left half-plane."""
    D = _trim(D)
    if len(D) == 1:
        return D[0] != 0
    if D[0] < 0:
        D = [-c for c in D]
    if any(c <= 0 for c in D):
        return False
    rows = [D[0::2], D[1::2]]
    while len(rows[-1]) > 0 and len(rows) < len(D):
        a, b = rows[-2], rows[-1]
        if b[0] == 0:
            return False
        b_ext = b + [Fraction(0)] * (len(a) - len(b) + 1)
        new = [(b[0] * a[i + 1] - a[0] * b_ext[i + 1]) / b[0] for i in range(len(a) - 1)]
        rows.append(new)
    firsts = [r[0] for r in rows if len(r) > 0]
    return len(firsts) == len(D) and all(f > 0 for f in firsts)
