"""The floating-point side of the validated l1 norms: exact structural reduction, balancing,
the zero crossings that place the cuts, and a float estimate of the norm.

Nothing here is proven except :func:`reduce_structurally` (an exact graph argument) and
:func:`balance` (a similarity by powers of two); the crossings only decide where
:func:`workbench.worstcase.validated.l1.l1_upper` cuts the horizon.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import scipy.linalg as sla

#: Largest modal grid (time points times states) whose exponentials are kept for the other
#: channels of the same state matrix (:func:`_grid_exponentials`; 16 bytes each).
KEPT_GRID = 2**18
CHUNK = 65536  # times per block of the modal evaluation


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


def _floats(A: np.ndarray) -> tuple[tuple[int, ...], bytes]:
    """``(shape, bytes)`` of the floats of *A*: the key of the decompositions kept below."""
    return A.shape, np.ascontiguousarray(A, float).tobytes()


@lru_cache(maxsize=32)
def _balancing(shape: tuple[int, ...], a: bytes) -> np.ndarray:
    """The diagonal scaling of :func:`balance`, kept by the floats of ``A`` (read-only)."""
    A = np.frombuffer(a, float).reshape(shape)
    _, (scale, _) = sla.matrix_balance(A, permute=False, separate=True)
    scale = np.array(scale, float)
    scale.setflags(write=False)
    return scale


def balance(
    A: np.ndarray, B: np.ndarray, C: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(T^-1 A T, T^-1 B, C T)`` with ``T`` diagonal, powers of two (exact in floats).

    Balancing makes the infinity norms of the Taylor remainders realistic; the impulse response
    is the same function, and no rounding happens (a scaling that would round is not applied).
    """
    if A.shape[0] == 0:
        return A, B, C
    scale = _balancing(*_floats(A))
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


@lru_cache(maxsize=16)
def _eigen(shape: tuple[int, ...], a: bytes) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
    """``eigvals(A)``, ``eig(A)`` and whether its eigenvectors are usable (finite, condition
    number at most 1e8), kept by the floats of ``A`` (read-only): every channel of one state
    matrix reads the same decomposition."""
    A = np.frombuffer(a, float).reshape(shape)
    eig = np.linalg.eigvals(A)
    lam, V = np.linalg.eig(A)
    good = bool(np.all(np.isfinite(V)) and not np.linalg.cond(V) > 1e8)
    for x in (eig, lam, V):
        x.setflags(write=False)
    return eig, lam, V, good


def _modal(A: np.ndarray, B: np.ndarray, C: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """Eigenvalues and residues of ``C e^{At} B`` in floats, None if the eigenvectors are poor."""
    _, lam, V, good = _eigen(*_floats(A))
    if not good:
        return None
    res = (C @ V).ravel() * np.linalg.solve(V, B).ravel()
    return lam, res


@lru_cache(maxsize=8)
def _grid_exponentials(
    shape: tuple[int, ...], a: bytes, n: int, step: float
) -> tuple[np.ndarray, ...]:
    """The blocks of ``exp(outer(t, lam))`` on the grid ``t = arange(n + 1) * step`` (read-only),
    kept by the floats of ``A`` and the grid: the channels of one state matrix share them."""
    lam = _eigen(shape, a)[1]
    t = np.arange(n + 1) * step
    out = []
    for start in range(0, t.size, CHUNK):
        e = np.exp(np.outer(t[start : start + CHUNK], lam))
        e.setflags(write=False)
        out.append(e)
    return tuple(out)


def _modal_eval(
    modal: tuple[np.ndarray, np.ndarray],
    t: np.ndarray,
    order: int,
    exps: tuple[np.ndarray, ...] | None = None,
) -> np.ndarray:
    """``h`` (order 0), ``h'`` (1) or ``F = int_0^t h`` (-1) at the times *t*, from the modes;
    *exps*: the blocks of ``exp(outer(t, lam))`` when already computed."""
    lam, res = modal
    out = np.empty(t.size)
    for block, start in enumerate(range(0, t.size, CHUNK)):
        tt = t[start : start + CHUNK]
        e = np.exp(np.outer(tt, lam)) if exps is None else exps[block]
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
    key = _floats(A)
    eig = _eigen(*key)[0]
    fastest = float(np.max(np.abs(eig))) if eig.size else 1.0
    modal = _modal(A, B, C)
    per_period = 40 if modal is not None else 20 * 2 * np.pi  # Newton follows the modal grid
    n = int(min(2_000_000, max(2000, np.ceil(horizon * fastest * per_period / (2 * np.pi)))))
    step = horizon / n
    grid = np.arange(n + 1) * step
    if modal is not None:
        exps = _grid_exponentials(*key, n, step) if (n + 1) * A.shape[0] <= KEPT_GRID else None
        h = _modal_eval(modal, grid, 0, exps)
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
