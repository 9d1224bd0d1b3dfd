r"""Beyond the paper: where the rel-deg-2 SPR condition holds, and robustness of a common P.

SPR region. With :math:`W_m = k_m/(s^2 + 2\zeta_m\omega_m s + \omega_m^2)` the condition of
``kyp-rel-deg-2`` is that :math:`W_m(s)(s + p_0)` be SPR; the even part of
:math:`\operatorname{Re}` is :math:`k_m(p_0\omega_m^2 + (2\zeta_m\omega_m - p_0)\omega^2)`, so
the region is exactly :math:`0 < p_0 < 2\zeta_m\omega_m`. :func:`spr_region` decides every grid
point with the exact test of :mod:`workbench.verify.spr` and counts disagreements with that
formula.

Robustness. (a) A common :math:`P` for the KYP conditions of all plants in a box of first-mode
frequency and damping: :math:`B_1` depends on the plant through :math:`\theta_1^* = a_1 - b_1`
(:math:`a_1 = 2\zeta\omega`), so :math:`P B_1 = C_c` for two plants forces
:math:`P (B_1 - B_1') = 0`, impossible for :math:`P > 0` unless :math:`B_1 = B_1'`.
(b) Quadratic stability of the matched loop with the nominal :math:`\theta^*` frozen: the loop
matrix is affine in :math:`(a_0, a_1) = (\omega^2, 2\zeta\omega)`, so LMIs at the four corners
of the :math:`(a_0, a_1)` box containing the :math:`(\omega, \zeta)` box prove it for the whole
box; :func:`largest_quadratic_stability` bisects the relative size.
"""

from __future__ import annotations

from typing import Any

import cvxpy as cp
import numpy as np
import scipy.linalg as sla

from workbench.control.matching import error_model
from workbench.errors import ParameterError
from workbench.plant.model import Plant, modal_plant
from workbench.study.model import Mrac
from workbench.verify.lmi import solve
from workbench.verify.spr import spr_test


def spr_region(
    *, p0: np.ndarray, zeta_m: np.ndarray, omega_m: np.ndarray, k_m: float = 1.0
) -> dict[str, Any]:
    """Exact SPR verdict of W_m(s)(s + p0) on a (p0, zeta_m, omega_m) grid.

    Returns ``spr`` (bool array, shape ``(len(p0), len(zeta_m), len(omega_m))``), the analytic
    ``formula`` (:math:`0 < p_0 < 2\\zeta_m\\omega_m`) and the number of ``mismatches``.
    """
    spr = np.zeros((len(p0), len(zeta_m), len(omega_m)), bool)
    for i, p in enumerate(p0):
        for j, z in enumerate(zeta_m):
            for k, w in enumerate(omega_m):
                spr[i, j, k] = spr_test([k_m, k_m * p], [1.0, 2 * z * w, w * w], grid_points=0).spr
    P, Z, W = np.meshgrid(p0, zeta_m, omega_m, indexing="ij")
    formula = (P > 0) & (P < 2 * Z * W)
    return {
        "p0": np.asarray(p0),
        "zeta_m": np.asarray(zeta_m),
        "omega_m": np.asarray(omega_m),
        "spr": spr,
        "formula": formula,
        "mismatches": int(np.sum(spr != formula)),
    }


def design_point(mrac: Mrac) -> dict[str, float]:
    """The design's (p0, zeta_m, omega_m) and its SPR margin b1 - p0 (absolute and relative)."""
    b1, b0 = float(mrac.reference_den[1]), float(mrac.reference_den[2])
    w = float(np.sqrt(b0))
    return {
        "p0": float(mrac.p0),
        "zeta_m": b1 / (2 * w),
        "omega_m": w,
        "margin": b1 - float(mrac.p0),
        "relative_margin": (b1 - float(mrac.p0)) / b1,
    }


def _modal_gains(plant: Plant) -> tuple[float, float, float]:
    """``(b, c, c_tip)`` of a one-mode plant in the coordinates :math:`(\\eta, \\dot\\eta)`.

    A plant already in that form (``A = [[0, 1], [-w^2, -2 zeta w]]``, ``B = [0, b]``,
    ``C = [c, 0]``: the beam's) keeps its own; any other realisation (a user's) is taken to
    :math:`\\eta = y`, :math:`T = [C; CA]`, so ``b = CAB = k_p`` and ``c = 1``.
    """
    A = np.asarray(plant.A, float)
    B, C = np.asarray(plant.B_u, float).ravel(), np.asarray(plant.C, float).ravel()
    tip = np.asarray(plant.C_tip, float).ravel()
    if A[0, 0] == 0 and A[0, 1] == 1 and B[0] == 0 and C[1] == 0:
        return float(B[1]), float(C[0]), float(tip[0])
    T = np.vstack([C, C @ A])
    if abs(float(C @ B)) > 1e-12 * float(np.linalg.norm(C) * np.linalg.norm(B)) or (
        abs(np.linalg.det(T)) <= 1e-12 * float(np.linalg.norm(T)) ** 2
    ):
        raise ParameterError(
            "plant must have relative degree 2 and an invertible [C; CA] for the robustness box"
        )
    return float(C @ A @ B), 1.0, float(np.linalg.solve(T.T, tip)[0])


def perturbed(plant: Plant, omega_scale: float, zeta_scale: float, kp_scale: float = 1.0) -> Plant:
    """The one-mode plant with its frequency, damping and k_p scaled (same c, coordinates).

    ``k_p = c b`` is scaled through the input gain ``b``, which the disturbance shares (eq 11).
    """
    if plant.n_states != 2:
        raise ParameterError(
            f"plant must have one mode (2 states) for the robustness box, got {plant.n_states}"
        )
    w = plant.natural_frequencies_rad_s[0] * omega_scale
    z = plant.damping_ratios[0] * zeta_scale
    b, c, c_tip = _modal_gains(plant)
    return modal_plant(
        name="perturbed",
        omegas=np.array([w]),
        zetas=np.array([z]),
        b_modal=np.array([kp_scale * b]),
        c_modal=np.array([c]),
        c_tip_modal=np.array([c_tip]),
        output_label=plant.output_label,
    )


def common_p_obstruction(
    plant: Plant,
    mrac: Mrac,
    delta: float,
    *,
    omega_scale: tuple[float, float] | None = None,
    zeta_scale: tuple[float, float] | None = None,
) -> dict[str, Any]:
    """Exact obstruction (a): the spread of B_1 over the corners of the box.

    The box is ``omega_scale x zeta_scale`` (factors on the first mode's frequency and damping),
    by default ``[1 - delta, 1 + delta]`` on both.
    """
    ref = error_model(plant, mrac)
    base = perturbed(plant, 1.0, 1.0)
    B = error_model(base, mrac).B_1
    spread = 0.0
    ws = omega_scale or (1 - delta, 1 + delta)
    zs = zeta_scale or (1 - delta, 1 + delta)
    for sw in ws:
        for sz in zs:
            spread = max(
                spread, float(np.linalg.norm(error_model(perturbed(plant, sw, sz), mrac).B_1 - B))
            )
    return {
        "delta": delta,
        "max_norm_B1_difference": spread,
        "norm_B1": float(np.linalg.norm(B)),
        "impossible": spread > 1e-12 * float(np.linalg.norm(B)),
        "theta4_star": float(ref.theta_star[-1]),
    }


def _frozen_loop(plant: Plant, theta: np.ndarray, mrac: Mrac) -> np.ndarray:
    """Matched-loop matrix A_c of ``plant`` with theta frozen at ``theta`` (same structure)."""
    em = error_model(plant, mrac, require_hurwitz=False)
    n = em.n
    m = n - 1
    A_p = np.asarray(plant.A, float)
    B_p = np.asarray(plant.B_u, float).reshape(-1, 1)
    C_p = np.asarray(plant.C, float).reshape(-1, 1)
    t1, t2 = theta[:m].reshape(1, -1), theta[m : 2 * m].reshape(1, -1)
    t3 = float(theta[2 * m])
    return np.block(
        [
            [A_p + t3 * B_p @ C_p.T, B_p @ t1, B_p @ t2],
            [t3 * em.g @ C_p.T, em.F + em.g @ t1, em.g @ t2],
            [em.g @ C_p.T, np.zeros((m, m)), em.F],
        ]
    )


def corner_plants(plant: Plant, delta: float) -> list[Plant]:
    """Plants at the corners of the (a0, a1) box containing the +-delta (omega, zeta) box."""
    w0, z0 = plant.natural_frequencies_rad_s[0], plant.damping_ratios[0]
    out = []
    for a0 in ((w0 * (1 - delta)) ** 2, (w0 * (1 + delta)) ** 2):
        for a1 in (2 * z0 * w0 * (1 - delta) ** 2, 2 * z0 * w0 * (1 + delta) ** 2):
            w = np.sqrt(a0)
            out.append(perturbed(plant, w / w0, a1 / (2 * w) / z0))
    return out


def quadratic_stability(plant: Plant, mrac: Mrac, delta: float) -> dict[str, Any]:
    """Common P > 0 with P A_i + A_i^T P < 0 at the four corners (theta* nominal, frozen).

    Posed as: minimise kappa s.t. I <= P <= kappa I, P A_i + A_i^T P <= -I (scaled A_i);
    ``holds`` needs the returned P to pass P >= I/2 and P A_i + A_i^T P <= -I/2 in numpy;
    ``margin`` = 1 / cond(P).
    """
    theta = error_model(plant, mrac).theta_star
    mats = [_frozen_loop(p, theta, mrac) for p in corner_plants(plant, delta)]
    _, T = sla.matrix_balance(mats[0], permute=False, separate=False)
    Ti = np.linalg.inv(T)  # one diagonal similarity (balancing the first corner) for all
    scaled = [Ti @ A @ T for A in mats]
    scale = max(float(np.linalg.norm(A, 2)) for A in scaled)
    scaled = [A / scale for A in scaled]
    n = mats[0].shape[0]
    P, kappa = cp.Variable((n, n), symmetric=True), cp.Variable()
    eye = np.eye(n)
    # homogeneous in P: feasibility of P >= I, PA + A^T P <= -I is strict feasibility
    cons = [P >> eye, P << kappa * eye]
    cons += [-(P @ A + A.T @ P) >> eye for A in scaled]
    prob = cp.Problem(cp.Minimize(kappa), cons)
    try:
        solve(prob, "CLARABEL")
        status = str(prob.status)
    except cp.error.SolverError as exc:  # pragma: no cover - solver crash
        status = f"solver_error: {exc}"
    if P.value is None:
        return {"delta": delta, "status": status, "holds": False, "margin": None}
    Pv = 0.5 * (P.value + P.value.T)
    p_min = float(np.min(np.linalg.eigvalsh(Pv)))
    l_max = max(float(np.max(np.linalg.eigvalsh(Pv @ A + A.T @ Pv))) for A in scaled)
    cond = float(np.linalg.cond(Pv))
    ok = p_min > 0.5 and l_max < -0.5  # re-checked: P >= I/2 and Lyapunov <= -I/2 in numpy
    return {
        "delta": delta,
        "status": status,
        "lambda_min_P": p_min,
        "lambda_max_lyap": l_max,
        "cond_P": cond,
        "margin": 1.0 / cond,
        "holds": bool(ok),
        "corner_max_real_eig": [float(np.max(np.linalg.eigvals(A).real)) for A in mats],
    }


def largest_quadratic_stability(
    plant: Plant, mrac: Mrac, *, upper: float = 0.9, iterations: int = 8
) -> dict[str, Any]:
    """Bisection on delta in [0, upper] for :func:`quadratic_stability`."""
    lo, hi = 0.0, upper
    top = quadratic_stability(plant, mrac, upper)
    if top["holds"]:
        return {"delta_max": upper, "bracket": [upper, upper], "at_upper": top}
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        if quadratic_stability(plant, mrac, mid)["holds"]:
            lo = mid
        else:
            hi = mid
    return {"delta_max": lo, "bracket": [lo, hi], "at_lower": quadratic_stability(plant, mrac, lo)}
