r"""The adaptive loops as a linear system driven by three bounded signals (exact rational data).

For ``mrac`` and ``mrac_smc`` with ``r = 0`` (so :math:`y_m = 0`, :math:`e_1 = y`) write
:math:`\theta = \theta_0 + \tilde\theta` (here :math:`\tilde\theta` is the excursion from
:math:`\theta(0)`, not from :math:`\theta^*`) and collect the non-adaptive states in
:math:`z = [x_p; w_1; w_2; \varphi; z_{e_1}]`. With the frozen loop
:math:`\dot z = A_0 z + B_d d + B_v u_p'` (``fixed`` at :math:`\theta_0`) the adaptive loop is

.. math::

    \dot z = A_0 z + B_d d + B_v v + B_s u_s, \qquad
    v = \tilde\theta^T w - \mathrm{sgn}(\rho^*)\,\varphi^T\Gamma\varphi\, y, \qquad
    \dot{\tilde\theta} = -\mathrm{sgn}(\rho^*)\,\Gamma\, y\, \varphi,

:math:`u_s = -\eta\tanh(a s)`, :math:`s = C_s z`. Since :math:`\dot\varphi = -p_0\varphi + w`,
:math:`v = \dot\psi + p_0\psi` exactly, with :math:`\psi = \tilde\theta^T\varphi` (eq 30's
:math:`u_p = (s + p_0)[\theta^T\varphi]`), so :math:`\zeta = z - B_v\psi` (:math:`\zeta(0) = 0`)
obeys the *linear* system (the transformation of eq 24)

.. math::

    \dot\zeta = A\zeta + B_d d + B_\psi \psi + B_s r, \qquad
    A = A_0 - k B_s C_s, \quad B_\psi = (A_0 + p_0 I) B_v - k B_s C_s B_v,

after the loop transformation :math:`u_s = -k s + r`, :math:`k = c\,\eta a`,
:math:`|r| \le \rho_c(S) = \max_{|s| \le S} |k s - \eta\tanh(a s)|` while :math:`|s| \le S`.
Every output is :math:`C\zeta + (C B_v)\psi`: ``y``, ``s`` and each :math:`\varphi_i`.
Nothing is linearised: the identity holds along every solution.

:func:`build_model` computes all matrices in exact rational arithmetic from the loop's
setup (every float there is the rational number it represents), removes the states that no
input reaches (they stay exactly zero, e.g. :math:`\varphi_{2n}`, the filtered ``r``), keeps
only the states that span the exact reachable subspace
(:mod:`~workbench.worstcase.certify.adaptive.reduction`: the others are fixed combinations of
them along every solution from rest), scales
the states by powers of two (exact) and rounds to floats for the floating-point solvers;
``error`` keeps the exact difference so that validated checks can account for it.
:func:`~workbench.worstcase.certify.adaptive.fidelity.model_matches` proves that the model is
the loop's CasADi right-hand side (see there).
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np
import scipy.linalg as sla

from workbench.worstcase.certify.adaptive.reduction import reachable_subspace, restrict
from workbench.worstcase.certify.certificate import (
    NOT_APPLICABLE,
    NOT_AT_REST,
    Failed,
)

INPUTS = ("d", "psi", "r")
#: Whether :func:`build_model` restricts the system to its exact reachable subspace
#: (:func:`~workbench.worstcase.certify.adaptive.reduction.reachable_subspace`).
REDUCE = True
PERTURBED_INPUTS = (*INPUTS, "w")


@dataclass(frozen=True)
class PlantPerturbation:
    r"""Every plant of a box around the loop's own (centre) plant, as a bounded extra input.

    For a plant :math:`\dot x_p = A x_p + b(u + d)` whose matrices differ from the centre's
    :math:`(A_c, b_c)` only in row ``row`` (the modal acceleration),
    :math:`\dot x_p = A_c x_p + b_c(u + d) + e_{row} w` exactly, with
    :math:`w = \Delta a^T x_p + \Delta b\,(u + d)` and, for every plant of the box,
    :math:`|\Delta a_j| \le` ``state_gains[j]``, :math:`|\Delta b| \le` ``input_gain``
    (exact rationals, proven upper bounds).
    """

    row: int
    state_gains: tuple[Fraction, ...]
    input_gain: Fraction


def _q(x: Any) -> Fraction:
    return Fraction(float(x))


def qarray(M: Any) -> np.ndarray:
    """*M* as an object array of exact :class:`~fractions.Fraction` (floats taken exactly)."""
    a = np.asarray(M, float)
    out = np.empty(a.shape, dtype=object)
    for idx in np.ndindex(a.shape):
        out[idx] = _q(a[idx])
    return out


def qzeros(*shape: int) -> np.ndarray:
    out = np.empty(shape, dtype=object)
    out.fill(Fraction(0))
    return out


def to_float(M: np.ndarray) -> np.ndarray:
    """Round an exact array to the nearest floats."""
    return np.vectorize(float, otypes=[float])(M) if M.size else np.zeros(M.shape)


@dataclass(frozen=True, eq=False)
class AdaptiveModel:
    r"""The linear :math:`\zeta`-system of the module docstring for one loop and one ``c``.

    Attributes
    ----------
    A, B : numpy.ndarray of Fraction
        Exact ``A`` (``n x n``) and ``B = [B_d, B_psi, B_r]`` (``n x 3``; ``B_r = 0`` without SMC),
        with a fourth column ``B_w`` (the plant perturbation) when ``perturbation`` is set.
    outputs : dict
        Name (``"y"``, ``"s"``, ``"phi_i"``) -> ``(C, D)``, exact rows (``D`` per input). With a
        perturbation also the plant states ``"xp_j"``, the frozen control ``"u0"`` and the
        regressor entries ``"w_i"`` that bound :math:`|u|` and so :math:`|w|`.
    Af, Bf, outputs_f
        The same rounded to floats (what the solvers see).
    gamma, active : tuple
        Adaptation gains and the 0-based indices of the theta entries whose regressor
        :math:`\varphi_i` is reachable; the others never move.
    sign : int
        :math:`\mathrm{sgn}(\rho^*)`.
    smc : bool
        Whether the loop has the tanh compensator (``eta > 0``).
    eta, a, c : Fraction
        Compensator gain and slope, loop-transformation coefficient (``k = c eta a``).
    theta0 : numpy.ndarray
        :math:`\theta(0)`.
    centre : numpy.ndarray or None
        The theta the loop is frozen at, when it is not :math:`\theta(0)`.
    states : tuple of str
        Labels of the kept states (those spanning the reachable subspace; the model's
        coordinates are these states, scaled).
    """

    A: np.ndarray
    B: np.ndarray
    outputs: dict[str, tuple[np.ndarray, np.ndarray]]
    Af: np.ndarray
    Bf: np.ndarray
    outputs_f: dict[str, tuple[np.ndarray, np.ndarray]]
    gamma: tuple[float, ...]
    active: tuple[int, ...]
    sign: int
    smc: bool
    eta: Fraction
    a: Fraction
    c: Fraction
    theta0: np.ndarray
    states: tuple[str, ...]
    inputs: tuple[str, ...] = INPUTS
    perturbation: PlantPerturbation | None = None
    centre: np.ndarray | None = None

    @property
    def centre_offset(self) -> np.ndarray:
        r""":math:`\theta(0) - \theta_c` on the active entries (zeros without a centre)."""
        if self.centre is None:
            return np.zeros(len(self.active))
        return np.array([self.theta0[i] - self.centre[i] for i in self.active])

    @property
    def m(self) -> int:
        """Number of inputs (3, or 4 with a plant perturbation)."""
        return len(self.inputs)

    @property
    def n(self) -> int:
        return int(self.A.shape[0])

    @property
    def k(self) -> Fraction:
        """Slope of the linear part of the loop transformation, ``c eta a``."""
        return self.c * self.eta * self.a

    def phi_names(self) -> list[str]:
        return [f"phi_{i + 1}" for i in self.active]


@dataclass(frozen=True)
class _Parts:
    """The z-system in exact arithmetic, before the transformation."""

    A0: np.ndarray
    Bd: np.ndarray
    Bv: np.ndarray
    Bs: np.ndarray
    Cy: np.ndarray
    Cs: np.ndarray
    Cphi: np.ndarray
    Cw: np.ndarray
    up0: np.ndarray
    n_plant: int
    labels: tuple[str, ...]
    loop_index: tuple[int, ...]


def _parts(loop: Any, centre: np.ndarray | None = None) -> _Parts | Failed:
    """Exact z-system of the loop's setup, or the reason it does not fit the argument.

    *centre* (floats, taken exactly): freeze the loop there instead of at ``theta(0)``
    (:func:`build_model`).
    """
    from workbench.control.mrac import filter_realization

    setup = loop.setup
    ctrl, plant = setup["controller"], setup["plant"]
    Ap, Bu, Bd = qarray(plant["A"]), qarray(plant["B_u"]).ravel(), qarray(plant["B_d"]).ravel()
    Cp = qarray(plant["C"]).ravel()
    F, g = filter_realization(tuple(ctrl["lambda_den"]))
    Fq, gq = qarray(F), qarray(g)
    nf, npl = F.shape[0], Ap.shape[0]
    n_theta = 2 * nf + 2
    theta0 = qarray(ctrl["theta0"] if centre is None else centre)
    if theta0.shape != (n_theta,):
        return Failed(NOT_APPLICABLE, f"the freezing centre needs {n_theta} entries")
    p0 = _q(ctrl["p0"])
    smc = ctrl["smc"]
    filtered = bool(smc["enabled"]) and smc["derivative"] == "filtered"
    labels = list(loop.state_labels)
    plant_labels = list(plant["state_labels"])
    w1 = [s for s in labels if s == "w1" or s.startswith("w1_")]
    w2 = [s for s in labels if s == "w2" or s.startswith("w2_")]
    phis = [f"phi_{i + 1}" for i in range(n_theta)]
    z_labels = plant_labels + w1 + w2 + phis + (["z_e1"] if filtered else [])
    if len(w1) != nf or len(w2) != nf or any(s not in labels for s in z_labels):
        return Failed(
            NOT_APPLICABLE, "the loop's states are not the MRAC states this argument is written for"
        )
    x0 = np.asarray(loop.x0, float)
    th = loop.theta_slice()
    rest = np.delete(x0, np.arange(th.start, th.stop))
    if np.any(rest != 0) or not np.array_equal(x0[th], np.asarray(ctrl["theta0"], float)):
        return Failed(NOT_AT_REST, "the loop does not start at rest with theta(0) = mrac.theta0")
    n = len(z_labels)
    iw1, iw2, iph = npl, npl + nf, npl + 2 * nf
    Cy = qzeros(n)
    Cy[:npl] = Cp
    Cw = qzeros(n_theta, n)  # w = [w1, w2, y, r = 0]
    for j in range(nf):
        Cw[j, iw1 + j] = Fraction(1)
        Cw[nf + j, iw2 + j] = Fraction(1)
    Cw[2 * nf, :] = Cy
    up0 = theta0 @ Cw  # u_p of the frozen loop, as a row over z
    A0 = qzeros(n, n)
    A0[:npl, :npl] = Ap
    A0[:npl, :] += np.outer(Bu, up0)
    A0[iw1 : iw1 + nf, iw1 : iw1 + nf] += Fq
    A0[iw1 : iw1 + nf, :] += np.outer(gq, up0)
    A0[iw2 : iw2 + nf, iw2 : iw2 + nf] += Fq
    A0[iw2 : iw2 + nf, :] += np.outer(gq, Cy)
    for i in range(n_theta):
        A0[iph + i, :] += Cw[i]
        A0[iph + i, iph + i] -= p0
    Bdz = qzeros(n)
    Bdz[:npl] = Bd
    Bv = qzeros(n)
    Bv[:npl] = Bu
    Bv[iw1 : iw1 + nf] = gq
    Bs = qzeros(n)
    Cs = qzeros(n)
    if smc["enabled"]:
        Bs[:npl] = Bu
        if ctrl["filter_input"] == "u":
            Bs[iw1 : iw1 + nf] = gq
        lam = _q(smc["lam"])
        if filtered:
            tau = _q(smc["derivative_tau"])
            iz = n - 1
            A0[iz, :] += Cy / tau
            A0[iz, iz] -= 1 / tau
            Cs = Cy * (1 / tau + lam)
            Cs[iz] -= 1 / tau
        else:
            # the product the simulated loop uses (build_closed_loop: fl(C_p A_p)), taken
            # exactly; model_matches proves it is the loop's coefficient
            CpAp = np.asarray(plant["C"], float).reshape(1, -1) @ np.asarray(plant["A"], float)
            Cs[:npl] = qarray(CpAp).ravel() + lam * Cp
    Cphi = qzeros(n_theta, n)
    for i in range(n_theta):
        Cphi[i, iph + i] = Fraction(1)
    index = tuple(labels.index(s) for s in z_labels)
    return _Parts(A0, Bdz, Bv, Bs, Cy, Cs, Cphi, Cw, up0, npl, tuple(z_labels), index)


def _reachable(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """States reached from B's columns in the sparsity graph of A (the rest stay zero)."""
    nz = np.vectorize(lambda v: v != 0, otypes=[bool])
    adj = nz(A) if A.size else np.zeros(A.shape, bool)
    seen = np.any(nz(B), axis=1) if B.size else np.zeros(A.shape[0], bool)
    while True:
        new = seen | np.any(adj[:, seen], axis=1)
        if np.array_equal(new, seen):
            return seen
        seen = new


def build_model(
    loop: Any,
    c: float | Fraction = 0,
    perturbation: PlantPerturbation | None = None,
    centre: np.ndarray | None = None,
) -> AdaptiveModel | Failed:
    r"""The exact :class:`AdaptiveModel` of an ``mrac``/``mrac_smc`` loop, or why there is none.

    Parameters
    ----------
    loop : ClosedLoop
        An adaptive loop of :func:`workbench.control.loop.build_closed_loop`.
    c : float or Fraction
        Loop-transformation coefficient (``k = c eta a``); ignored without SMC.
    perturbation : PlantPerturbation, optional
        Cover every plant of a box around the loop's plant (fourth input ``w``).
    centre : numpy.ndarray, optional
        Freeze the loop at this theta (floats, taken exactly) instead of at ``theta(0)``: then
        :math:`\tilde\theta = \theta - \theta_c` starts at :math:`\theta(0) - \theta_c`
        (``centre_offset``), while :math:`\psi = \tilde\theta^T\varphi` and
        :math:`\zeta` still start at 0 (:math:`\varphi(0) = 0`). The frozen matrix is
        :math:`A_0(\theta_c) = A_0(\theta(0)) + B_v(\theta_c - \theta(0))^T C_w` exactly
        (:func:`~workbench.worstcase.certify.adaptive.fidelity.centre_matches` proves it), so
        the identity of the module docstring holds as before. Not with *perturbation*.
    """
    setup = loop.setup
    ctrl = setup.get("controller", {}) if isinstance(setup, dict) else {}
    if not ctrl.get("adaptive"):
        return Failed(NOT_APPLICABLE, "the loop is not adaptive (mrac or mrac_smc)")
    if centre is not None and perturbation is not None:
        return Failed(NOT_APPLICABLE, "a freezing centre is not combined with a plant box")
    parts = _parts(loop) if centre is None else _parts(loop, centre)
    if isinstance(parts, Failed):
        return parts
    smc = ctrl["smc"]
    eta, a = _q(smc["eta"]), _q(smc["a"])
    uses_smc = bool(smc["enabled"]) and eta != 0
    cq = Fraction(c) if uses_smc else Fraction(0)
    k = cq * eta * a
    p0 = _q(ctrl["p0"])
    A0, Bv, Bs, Cs = parts.A0, parts.Bv, parts.Bs, parts.Cs
    n = A0.shape[0]
    ident = qzeros(n, n)
    for i in range(n):
        ident[i, i] = Fraction(1)
    CsBv = Cs @ Bv
    A = A0 - k * np.outer(Bs, Cs)
    Bpsi = (A0 + p0 * ident) @ Bv - k * CsBv * Bs
    Br = Bs if uses_smc else qzeros(n)
    columns = [parts.Bd, Bpsi, Br]
    inputs: tuple[str, ...] = INPUTS
    if perturbation is not None:
        if not 0 <= perturbation.row < parts.n_plant:
            return Failed(NOT_APPLICABLE, "the plant perturbation's row is not a plant state")
        if len(perturbation.state_gains) != parts.n_plant:
            return Failed(NOT_APPLICABLE, "the plant perturbation needs one gain per plant state")
        Bw = qzeros(n)
        Bw[perturbation.row] = Fraction(1)
        columns.append(Bw)
        inputs = PERTURBED_INPUTS
    B = np.column_stack(columns)
    raw: dict[str, tuple[np.ndarray, np.ndarray]] = {}

    def out(C: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        D = qzeros(len(inputs))
        D[1] = C @ Bv
        return C, D

    raw["y"] = out(parts.Cy)
    if uses_smc:
        raw["s"] = out(Cs)
    keep = _reachable(A, B)
    n_theta = parts.Cphi.shape[0]
    active = tuple(i for i in range(n_theta) if keep[parts.labels.index(f"phi_{i + 1}")])
    for i in active:
        raw[f"phi_{i + 1}"] = out(parts.Cphi[i])
    if perturbation is not None:
        for j in range(parts.n_plant):
            row = qzeros(n)
            row[j] = Fraction(1)
            raw[f"xp_{j + 1}"] = out(row)
        # the plant input is u0 + v + r: the frozen control plus the linear part -k s of the
        # compensator, then v, then the loop transformation's remainder r (|r| <= rho)
        raw["u0"] = out(parts.up0 - k * Cs if uses_smc else parts.up0)
        for i in active:
            raw[f"w_{i + 1}"] = out(parts.Cw[i])
    A, B = A[np.ix_(keep, keep)], B[keep]
    raw = {name: (C[keep], D) for name, (C, D) in raw.items()}
    states = tuple(s for s, k_ in zip(parts.labels, keep, strict=True) if k_)
    # the exact reachable subspace: zeta = V zeta_P along every solution (see
    # reachable_subspace), so the model keeps only the pivot states
    subspace = reachable_subspace(A, B) if REDUCE else None
    if subspace is not None and (restricted := restrict(A, B, *subspace)) is not None:
        pivots, V = subspace
        A, B = restricted
        raw = {name: (C @ V, D) for name, (C, D) in raw.items()}
        states = tuple(states[i] for i in pivots)
    # exact power-of-two scaling for conditioning: zeta_new = diag(1/sc) zeta
    Af0 = to_float(A)
    if Af0.size:
        _, (sc, _perm) = sla.matrix_balance(Af0, permute=False, separate=True)
    else:
        sc = np.ones(0)
    scq = [Fraction(float(v)) for v in sc]
    for i in range(A.shape[0]):
        for j in range(A.shape[0]):
            A[i, j] = A[i, j] * scq[j] / scq[i]
        for j in range(B.shape[1]):
            B[i, j] = B[i, j] / scq[i]
    raw = {
        name: (np.array([C[j] * scq[j] for j in range(len(scq))], dtype=object), D)
        for name, (C, D) in raw.items()
    }
    gamma = tuple(float(ctrl["gamma"][i]) for i in active)
    return AdaptiveModel(
        A=A,
        B=B,
        outputs=raw,
        Af=to_float(A),
        Bf=to_float(B),
        outputs_f={name: (to_float(C), to_float(D)) for name, (C, D) in raw.items()},
        gamma=gamma,
        active=active,
        sign=int(ctrl["sign_rho"]),
        smc=uses_smc,
        eta=eta,
        a=a,
        c=cq,
        theta0=np.asarray(ctrl["theta0"], float),
        states=states,
        inputs=inputs,
        perturbation=perturbation,
        centre=None if centre is None else np.asarray(centre, float),
    )
