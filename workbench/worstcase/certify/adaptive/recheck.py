r"""Independent validated re-check of an adaptive-loop certificate (:func:`recheck_adaptive`).

The model is rebuilt exactly from the loop's setup and proven equal to its CasADi right-hand side
(:func:`~workbench.worstcase.certify.adaptive.fidelity.model_matches`);
every matrix inequality (each dissipation certificate and the Lyapunov weight) is decided in
exact rational arithmetic on the exact model; every l1 norm is a validated ball-arithmetic bound
(:func:`workbench.worstcase.validated.l1.l1_upper`) of the float model plus a proven bound on the
difference to the exact model (:func:`rounding_terms`); the excursion map is evaluated in arb
balls at the claimed point, which must be a strict post-fixed point.
"""

from __future__ import annotations

import time
from fractions import Fraction
from typing import Any

import numpy as np
from flint import arb, ctx

from workbench.worstcase.certify.adaptive.dissipation import check_lyapunov, check_rate
from workbench.worstcase.certify.adaptive.excursion import Rates, Search, excursion_step, qball
from workbench.worstcase.certify.adaptive.fidelity import model_matches
from workbench.worstcase.certify.adaptive.model import (
    AdaptiveModel,
    PlantPerturbation,
    build_model,
    qarray,
)
from workbench.worstcase.certify.certificate import (
    CHECK_FAILED,
    NOT_APPLICABLE,
    NOT_VALIDATED,
    PASSED,
    BoundCertificate,
    Failed,
    Recheck,
)
from workbench.worstcase.problem import WorstCaseProblem
from workbench.worstcase.validated.l1 import float_up, l1_upper

PRECISION = 128


def _proportional(model: AdaptiveModel, k: int) -> tuple[int, Fraction] | None:
    """An earlier input column ``j`` with ``Bf[:, k] = alpha Bf[:, j]`` exactly, if any."""
    bk = model.Bf[:, k]
    nz = np.flatnonzero(bk)
    if nz.size == 0:
        return None
    for j in range(k):
        bj = model.Bf[:, j]
        if not np.array_equal(np.flatnonzero(bj), nz):
            continue
        alpha = Fraction(float(bk[nz[0]])) / Fraction(float(bj[nz[0]]))
        if all(Fraction(float(bk[i])) == alpha * Fraction(float(bj[i])) for i in nz):
            return j, alpha
    return None


#: Validated l1 tables by the float model's numbers, most recently used last: the model frozen
#: at theta(0) does not depend on dbar, so a loop certified at several dbar values (a run's
#: region) encloses its norms once per process.
_L1_TABLES: dict[tuple[Any, ...], dict[str, list[arb]]] = {}
L1_TABLES_KEPT = 8


def _l1_key(model: AdaptiveModel, horizon: float) -> tuple[Any, ...]:
    """Everything :func:`_l1_validated` reads: the float model's matrices, every output's row
    and feed-through, the horizon and the working precision."""
    outs = tuple(
        (name, np.asarray(C, float).tobytes(), np.asarray(D, float).tobytes())
        for name, (C, D) in model.outputs_f.items()
    )
    Af, Bf = np.asarray(model.Af, float), np.asarray(model.Bf, float)
    return (Af.shape, Af.tobytes(), Bf.shape, Bf.tobytes(), outs, float(horizon), ctx.prec)


def _l1_validated(model: AdaptiveModel, horizon: float) -> dict[str, list[arb]] | Failed:
    """Validated l1 norm (plus feed-through) of every output-input channel of the float model.

    Two exact shortcuts, each an identity of the norm: a repeated output row reuses its norm,
    and an input column that is an exact multiple ``alpha`` of an earlier one (both without
    feed-through) gets ``|alpha|`` times that column's norm (the plant perturbation enters
    along the disturbance's direction). The table is a function of the float model, the
    horizon and the precision alone (:func:`_l1_key`), and is kept per process
    (:data:`_L1_TABLES`).
    """
    key = _l1_key(model, horizon)
    kept = _L1_TABLES.pop(key, None)
    if kept is None:
        got = _l1_table(model, horizon)
        if isinstance(got, Failed):
            return got
        kept = got
    _L1_TABLES[key] = kept
    while len(_L1_TABLES) > L1_TABLES_KEPT:
        _L1_TABLES.pop(next(iter(_L1_TABLES)))
    return {name: list(row) for name, row in kept.items()}


def _l1_table(model: AdaptiveModel, horizon: float) -> dict[str, list[arb]] | Failed:
    """:func:`_l1_validated`, computed."""
    out: dict[str, list[arb]] = {}
    seen: dict[tuple[bytes, int, float], arb] = {}
    scaled = {k: _proportional(model, k) for k in range(model.m)}
    for name, (C, D) in model.outputs_f.items():
        row = [arb(0)] * model.m
        for k in range(model.m):
            if not (np.any(model.Bf[:, k] != 0) or D[k] != 0):
                continue
            key = (np.asarray(C, float).tobytes(), k, float(D[k]))
            if key in seen:
                row[k] = seen[key]
                continue
            prop = scaled[k]
            if prop is not None and D[k] == 0 and D[prop[0]] == 0:
                j, alpha = prop
                row[k] = row[j] * abs(qball(alpha))
            else:
                got = l1_upper(model.Af, model.Bf[:, k], C, float(D[k]), horizon=horizon)
                if not got.certified or got.upper is None:
                    return Failed(
                        NOT_VALIDATED,
                        f"validated l1 norm of {name} <- {model.inputs[k]}: {got.reason}",
                    )
                row[k] = arb(got.upper)
            seen[key] = row[k]
        out[name] = row
    return out


def _frob(M: np.ndarray) -> arb:
    """Upper ball for the Frobenius norm of an exact array."""
    total = Fraction(0)
    for v in np.ravel(M):
        total += v * v
    return qball(total).sqrt()


def rounding_terms(
    model: AdaptiveModel,
    PL: np.ndarray,
    alpha: Fraction,
    horizon: float,
    mu: Fraction,
    lam_up: Fraction,
) -> tuple[dict[str, list[arb]], list[arb]]:
    r"""Proven extra l1 per channel for the float model's rounding, and the state coefficients.

    With :math:`E = ` exact minus float data, the exact state obeys the float system driven by the
    extra input :math:`w = E_A\zeta + E_B u`; in the :math:`P_L` norm
    :math:`\|\zeta\|_{P_L} \le \tau\sum_k\|B_k\|_{P_L}U_k`,
    :math:`\tau = (1 - e^{-\alpha T})/\alpha`, and each output gains at most
    :math:`\frac{|C|}{\sqrt\mu}\tau\sqrt\Lambda(\frac{\|E_A\|_F}{\sqrt\mu} X_P + \|E_B\|U)
    + \frac{\|E_C\|}{\sqrt\mu}X_P + |E_D| U`.
    """
    a = qball(alpha)
    tau = (1 - (-a * arb(horizon)).exp()) / a
    Pq = qarray(PL)
    Pq = (Pq + Pq.T) * Fraction(1, 2)
    xco = []
    for k in range(model.m):
        b = model.B[:, k]
        xco.append(tau * qball(max(Fraction(0), b @ Pq @ b)).sqrt())
    smu, slam = qball(mu).sqrt(), qball(lam_up).sqrt()
    EA = _frob(model.A - qarray(model.Af))
    EB = [_frob(model.B[:, k] - qarray(model.Bf[:, k])) for k in range(model.m)]
    corr: dict[str, list[arb]] = {}
    for name, (C, D) in model.outputs.items():
        Cf, Df = model.outputs_f[name]
        EC = _frob(C - qarray(Cf))
        cf = _frob(qarray(Cf))
        row = []
        for k in range(model.m):
            w = slam * (EA * xco[k] / smu + EB[k])
            ED = abs(qball(D[k] - Fraction(float(Df[k]))))
            row.append(cf / smu * tau * w + EC / smu * xco[k] + ED)
        corr[name] = row
    return corr, xco


def checked_rates(
    model: AdaptiveModel,
    arr: dict[str, np.ndarray],
    PL: np.ndarray,
    horizon: float,
    pieces: int | None = None,
    forms: Any = None,
) -> dict[tuple[str, int], Rates] | Recheck:
    """The storages and multipliers of every adaptation integral (``P_/lam_/nu_<phi>_<sign>``
    in *arr*), each dissipation inequality decided exactly (:func:`check_rate`); with
    *pieces*, each must have that many storage pieces; with the exact *forms* of a constraint
    on psi, each must carry its multipliers ``mu_<phi>_<sign>`` and is checked with them. A
    failed :class:`Recheck` naming the first that does not hold."""
    rates: dict[tuple[str, int], Rates] = {}
    for nm in model.phi_names():
        for sign in (1, -1):
            key = f"{nm}_{'plus' if sign > 0 else 'minus'}"
            P, lam, nu = arr[f"P_{key}"], arr[f"lam_{key}"], arr[f"nu_{key}"]
            mu = None if forms is None else arr.get(f"mu_{key}")
            shaped = pieces is None or np.asarray(lam).shape[0] == pieces
            shaped = shaped and (forms is None) == (mu is None)
            if not (shaped and check_rate(model, nm, sign, P, lam, nu, PL, horizon, mu, forms)):
                return Recheck.failed(
                    CHECK_FAILED, f"dissipation inequality for {key} fails the exact check"
                )
            rates[(nm, sign)] = Rates(P, lam, nu, mu)
    return rates


def recheck_adaptive(
    problem: WorstCaseProblem,
    cert: BoundCertificate,
    *,
    perturbation: PlantPerturbation | None = None,
) -> Recheck:
    """Independent validated re-check of an adaptive certificate.

    *perturbation*: the certificate claims to cover every plant of a box around the loop's
    plant; the model is rebuilt with it (the caller derives it from the box, not from *cert*).

    Returns
    -------
    Recheck
        ``ok`` and ``status``, ``reason`` (when not ok); when ok, ``peak`` (proven upper bound
        on :math:`\\sup_{t\\le T}|y|`), ``delta`` (proven bounds on
        :math:`|\\theta_i - \\theta_i(0)|`, one per entry of theta), ``bound`` (the problem's
        objective) and ``wall_s``.
    """
    t0 = time.perf_counter()
    d = cert.details
    arr = cert.arrays
    if cert.bound is None or "c" not in d or "claimed" not in arr:
        return Recheck.failed(NOT_APPLICABLE, "the certificate carries no excursion fixed point")
    if abs(problem.dbar - d.get("dbar", -1)) > 0 or problem.horizon != d.get("horizon_s"):
        return Recheck.failed(NOT_APPLICABLE, "the certificate is for another dbar or horizon")
    loop = problem.loop
    differs = model_matches(loop)
    if differs is not None:
        return Recheck.failed(differs.status, differs.reason)
    model = build_model(loop, Fraction(d["c"]), perturbation)
    if isinstance(model, Failed):
        return Recheck.failed(model.status, model.reason)
    if list(model.active) != list(d["active"]):
        return Recheck.failed(
            NOT_APPLICABLE, "the certificate's active regressors differ from the loop's"
        )
    PL, alpha = arr["P_L"], Fraction(d["alpha"])
    lyap = check_lyapunov([model.A, qarray(model.Af)], PL, float(alpha))
    if isinstance(lyap, Failed):
        return Recheck.failed(lyap.status, lyap.reason)
    rates = checked_rates(model, arr, PL, problem.horizon)
    if isinstance(rates, Recheck):
        return rates
    old = ctx.prec
    ctx.prec = PRECISION
    try:
        table = _l1_validated(model, problem.horizon)
        if isinstance(table, Failed):
            return Recheck.failed(table.status, table.reason)
        corr, xco = rounding_terms(model, PL, alpha, problem.horizon, lyap["mu"], lyap["Lam"])
        table = {nm: [row[k] + corr[nm][k] for k in range(model.m)] for nm, row in table.items()}
        s = Search(model, table, PL, float(alpha), xco, rates)  # type: ignore[arg-type]
        claimed = [arb(float(v)) for v in arr["claimed"]]
        new, info = excursion_step(s, claimed, arb(problem.dbar), arb(problem.horizon), ball=True)
        below = all(n < c for n, c in zip(new, claimed, strict=True))
        if not below:
            return Recheck.failed(
                CHECK_FAILED, "the claimed excursion bounds are not a strict post-fixed point"
            )
        return passed(problem, model, float_up(info["Y"]), info["delta"], t0)
    finally:
        ctx.prec = old


def passed(
    problem: WorstCaseProblem, model: AdaptiveModel, peak: float, delta: list[Any], t0: float
) -> Recheck:
    """The passed re-check of a proven *peak* and excursion balls *delta* (one per active
    regressor), evaluated at the caller's working precision; *t0* is when the re-check began."""
    widths = [0.0] * len(model.theta0)
    for j, i in enumerate(model.active):
        widths[i] = float_up(delta[j])
    return Recheck(
        ok=True,
        status=PASSED,
        reason=None,
        peak=peak,
        delta=widths,
        bound=objective_bound(problem, peak, delta, model),
        wall_s=time.perf_counter() - t0,
    )


def certified(
    cert: BoundCertificate,
    check: Recheck,
    *,
    method: str,
    assumptions: tuple[str, ...],
    candidates: dict[str, float | None],
) -> BoundCertificate:
    """The certificate *cert* as certified by its passed re-check *check*: the re-checked bound,
    with the re-check's verdict, excursion and peak bounds in its details."""
    details = {
        **cert.details,
        "recheck": check.to_dict(),
        "delta_bound": check.delta,
        "peak_bound": check.peak,
    }
    return BoundCertificate(
        bound=check.bound,
        certified=True,
        method=method,
        assumptions=assumptions,
        candidates=candidates,
        arrays=cert.arrays,
        details=details,
    )


def objective_bound(
    problem: WorstCaseProblem, peak: Any, delta: list[Any], model: AdaptiveModel
) -> float | None:
    """The bound on the problem's objective from the peak and the excursion bounds."""
    if problem.objective in ("peak", "final"):
        return float(peak) if isinstance(peak, float) else float_up(peak)
    if problem.objective == "energy":
        span = arb(problem.horizon) - arb(problem.window_start) + arb(problem.dt)
        return float_up(span * arb(peak) ** 2)
    full = [arb(0)] * len(model.theta0)
    for j, i in enumerate(model.active):
        full[i] = delta[j]
    ref = problem.theta_star
    if ref is None:
        return None
    total = arb(0)
    for i, di in enumerate(full):
        offset = abs(arb(float(model.theta0[i])) - arb(float(ref[i])))
        total += (offset + di) ** 2
    return float_up(total.sqrt())
