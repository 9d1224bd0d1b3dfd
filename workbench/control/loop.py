"""The closed loop (plant + MRAC filters + adaptive law + SMC + reference model), one CasADi ODE.

Public interface
----------------
``build_closed_loop(study, *, controller, plant, eta=None) -> ClosedLoop``

``controller`` is one of :data:`CONTROLLERS`:

``open_loop``  ``u = 0``.
``fixed``      :math:`u = \\theta_0^T w`, theta frozen at ``mrac.theta0``, no SMC (the paper's
               "non-adaptive" controller).
``fixed_smc``  ``fixed`` plus :math:`u_s = -\\eta\\tanh(a s)` (the paper's non-adaptive
               control with the sliding-mode compensator).
``mrac``       eqs 15-17, 30-31 (:mod:`workbench.control.mrac`).
``mrac_smc``   ``mrac`` plus :math:`u_s = -\\eta\\tanh(a s)`, eqs 32-35
               (:mod:`workbench.control.smc`); ``eta`` defaults to ``study.smc.eta`` (also for
               ``fixed_smc``).
``ideal``      :math:`u = \\theta^{*T} w` with the matching parameters of
               :func:`workbench.control.matching.theta_star`, no adaptation. A plant with more
               modes than the design model (the truth model) has no exact matching parameters
               for an n = 2 controller; there ``theta*`` of the design plant is used (the best
               the designer can know), recorded in ``setup.controller.theta0_source``.

:class:`ClosedLoop` holds ``rhs``, a CasADi Function with named inputs ``x, d, r, on`` and
outputs ``xdot, y, u, tip``:

* ``x`` is the full state, in this order (labels in :attr:`ClosedLoop.state_labels`): the plant's
  states (``eta_1, eta_1_dot, ...``), ``w1`` and ``w2`` (``w1_1, ...`` when n > 2), ``phi_1 ..
  phi_2n``, ``theta_1 .. theta_2n``, the reference model (``ym, ym_dot``) and, for ``mrac_smc``
  and ``fixed_smc`` with ``smc.derivative = "filtered"``, the differentiator state ``z_e1``.
  Every controller has the same states (apart from ``z_e1``), so states can be looked up by
  name in any loop; the non-adaptive controllers simply keep ``theta`` constant.
* ``d`` is the disturbance, entering with ``u`` (eq 11); ``r`` the reference input.
* ``on`` (0 or 1) gates the control: with ``on = 0`` the plant input is ``u = 0`` and theta does
  not adapt; the filters ``w1, w2, phi`` keep running when ``mrac.filters_before_on`` is true
  (else they are frozen too). ``w1`` is driven by the *applied* ``u_p`` (``filter_input = "u_p"``)
  or the applied total ``u`` (``"u"``), so it sees zero before the control switches on.
* ``y`` is the plant output :math:`y_p = C_p x_p`, ``u`` the applied plant input
  :math:`u_p + u_s`, ``tip`` the tip displacement :math:`C_{tip} x_p`.

:attr:`ClosedLoop.setup` is the JSON-able description of what is simulated (plant matrices,
controller parameters and every ambiguity resolved); ``control_on_s`` is filled in per scenario
by :func:`workbench.sim.simulate.simulate_scenario`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from workbench.control.mrac import filter_realization, mrac_law, reference_realization, sign_rho
from workbench.control.smc import filtered_derivative, sliding_surface, smc_control
from workbench.errors import ParameterError
from workbench.plant.model import Plant
from workbench.study.model import Study

CONTROLLERS = ("open_loop", "fixed", "fixed_smc", "mrac", "mrac_smc", "ideal")
SMC_CONTROLLERS = ("fixed_smc", "mrac_smc")
ADAPTIVE_CONTROLLERS = ("mrac", "mrac_smc")


@dataclass(frozen=True, eq=False)
class ClosedLoop:
    """A closed loop as one ODE :math:`\\dot x = f(x, d, r, on)`; see the module docstring.

    ``compensator`` (SMC loops only) is the same ODE with the compensator's output left free:
    inputs ``x, d, r, on, v`` and outputs ``xdot, y, s``, where ``rhs`` is this function at
    :math:`v = -\\eta \\tanh(a s)`. The worst-case bounds separate the linear part from the
    nonlinearity through it.
    """

    controller: str
    plant: Plant
    rhs: ca.Function
    x0: np.ndarray
    state_labels: tuple[str, ...]
    setup: dict[str, Any]
    compensator: ca.Function | None = None

    @property
    def n_states(self) -> int:
        return len(self.state_labels)

    def index(self, label: str) -> int:
        """Position of the state called *label* in ``x``."""
        if label not in self.state_labels:
            raise ParameterError(f"state must be one of {list(self.state_labels)}, got {label!r}")
        return self.state_labels.index(label)

    def theta_slice(self) -> slice:
        """Where ``theta_1 .. theta_2n`` sit in ``x``."""
        first = self.index("theta_1")
        count = sum(1 for s in self.state_labels if s.startswith("theta_"))
        return slice(first, first + count)


def _numbered(prefix: str, count: int) -> list[str]:
    return [prefix] if count == 1 else [f"{prefix}_{i + 1}" for i in range(count)]


def _theta_star(study: Study, plant: Plant) -> tuple[np.ndarray, str]:
    """theta* of *plant*, or of the design plant when *plant* has unmodelled modes."""
    from workbench.control.matching import theta_star  # matching builds on this package too

    if plant.n_states == 2 * study.plant.design_modes:
        return np.asarray(theta_star(plant, study.mrac), float).ravel(), plant.name
    from workbench.plant.from_study import plant_for

    design = plant_for(study, "design")
    return np.asarray(theta_star(design, study.mrac), float).ravel(), "design"


def build_closed_loop(
    study: Study, *, controller: str, plant: Plant, eta: float | None = None
) -> ClosedLoop:
    """Build the closed loop of *controller* around *plant* with the study's MRAC/SMC settings.

    Parameters
    ----------
    study
        Supplies ``mrac`` (eqs 15-17, 30-31, 36) and ``smc`` (eqs 32-35).
    controller
        One of :data:`CONTROLLERS`.
    plant
        Design or truth model (any number of modes); must be strictly proper (``D = 0``).
    eta
        SMC gain; ``None`` takes ``study.smc.eta`` (scenarios pass ``study.eta_for(name)``).

    Returns
    -------
    ClosedLoop

    Raises
    ------
    ParameterError
        Unknown controller, negative ``eta``, a plant with feed-through, or ``"ideal"``
        derivative on a plant with :math:`C_p B_p \\ne 0`.

    Examples
    --------
    >>> import workbench as wb
    >>> study = wb.load_study()
    >>> plant = wb.plant_for(study, "design")
    >>> loop = wb.build_closed_loop(study, controller="mrac_smc", plant=plant)
    >>> loop.n_states, loop.state_labels[:3], loop.rhs.name_in()
    (14, ('eta_1', 'eta_1_dot', 'w1'), ['x', 'd', 'r', 'on'])
    """
    if controller not in CONTROLLERS:
        raise ParameterError(
            f"controller must be one of {', '.join(CONTROLLERS)}, got {controller!r}"
        )
    if eta is not None and not (np.isfinite(eta) and eta >= 0):
        raise ParameterError(f"eta must be a finite number >= 0, got {eta!r}")
    m, s = study.mrac, study.smc
    eta_value = float(s.eta if eta is None else eta)
    A, Bu, Bd = (np.asarray(v, float) for v in (plant.A, plant.B_u, plant.B_d))
    Cp = np.asarray(plant.C, float).reshape(1, -1)
    Bu, Bd = Bu.reshape(-1), Bd.reshape(-1)
    if np.any(np.asarray(plant.D, float) != 0):
        raise ParameterError(f"plant.D must be 0 (a strictly proper plant), got {plant.D.tolist()}")
    derivative = s.derivative
    uses_smc = controller in SMC_CONTROLLERS
    if uses_smc and derivative == "ideal":
        cb = float((Cp @ Bu).item())
        if abs(cb) > 1e-12 * max(1.0, float(np.linalg.norm(Cp) * np.linalg.norm(Bu))):
            raise ParameterError(
                "smc.derivative = 'ideal' needs a plant with C_p B_p = 0 (relative degree >= 2), "
                f"got C_p B_p = {cb:.3g}"
            )
    F, g = filter_realization(m.lambda_den)
    Am, Bm, Cm, m_labels = reference_realization(m.reference_num, m.reference_den)
    nf = F.shape[0]
    n_theta = 2 * nf + 2
    if len(m.theta0) != n_theta or len(m.gamma) != n_theta:
        raise ParameterError(
            f"mrac.theta0 and mrac.gamma must have 2n = {n_theta} entries, "
            f"got {len(m.theta0)} and {len(m.gamma)}"
        )
    sign = sign_rho(plant, m)
    theta_init = np.asarray(m.theta0, float)
    theta_source = "mrac.theta0"
    if controller == "ideal":
        theta_init, matched = _theta_star(study, plant)
        theta_source = f"theta_star of the {matched} plant"
        if theta_init.shape != (n_theta,):
            raise ParameterError(f"theta_star must have {n_theta} entries, got {theta_init.shape}")

    npl = plant.n_states
    filtered = uses_smc and derivative == "filtered"
    sizes = [npl, nf, nf, n_theta, n_theta, len(m_labels), 1 if filtered else 0]
    labels = (
        list(plant.state_labels)
        + _numbered("w1", nf)
        + _numbered("w2", nf)
        + [f"phi_{i + 1}" for i in range(n_theta)]
        + [f"theta_{i + 1}" for i in range(n_theta)]
        + list(m_labels)
        + (["z_e1"] if filtered else [])
    )
    x = ca.SX.sym("x", sum(sizes))
    d, r, on = ca.SX.sym("d"), ca.SX.sym("r"), ca.SX.sym("on")
    parts = ca.vertsplit(x, list(np.cumsum([0, *sizes])))
    xp, w1, w2, phi, theta, xm = parts[:6]
    yp = ca.mtimes(ca.DM(Cp), xp)
    ym = ca.dot(ca.DM(Cm), xm)
    e1 = yp - ym
    w = ca.vertcat(w1, w2, yp, r)
    zero = ca.SX(0)
    u_s = zero
    z_dot = ca.SX(0, 1)
    if controller == "open_loop":
        u_p, theta_dot = zero, ca.SX.zeros(n_theta)
    elif controller in ("fixed", "fixed_smc", "ideal"):
        u_p, theta_dot = ca.dot(theta, w), ca.SX.zeros(n_theta)
    else:
        u_p, theta_dot = mrac_law(theta, w, phi, e1, np.asarray(m.gamma), sign)
    if uses_smc:
        if filtered:
            e1_dot, z_dot = filtered_derivative(e1, parts[6], s.derivative_tau)
        else:
            ym_dot = ca.dot(ca.DM(Cm), ca.mtimes(ca.DM(Am), xm) + ca.DM(Bm) * r)
            e1_dot = ca.mtimes(ca.DM(Cp @ A), xp) - ym_dot
        surface = sliding_surface(e1, e1_dot, s.lam)
        u_s = ca.SX.sym("v")  # the compensator's output, substituted below
    u_p_applied = on * u_p
    u = on * (u_p + u_s)
    drive = u_p_applied if m.filter_input == "u_p" else u
    gate = 1 if m.filters_before_on else on
    w1_dot = gate * (ca.mtimes(ca.DM(F), w1) + ca.DM(g) * drive)
    w2_dot = gate * (ca.mtimes(ca.DM(F), w2) + ca.DM(g) * yp)
    phi_dot = gate * (-m.p0 * phi + w)
    xp_dot = ca.mtimes(ca.DM(A), xp) + ca.DM(Bu) * u + ca.DM(Bd) * d
    xm_dot = ca.mtimes(ca.DM(Am), xm) + ca.DM(Bm) * r
    xdot = ca.vertcat(xp_dot, w1_dot, w2_dot, phi_dot, on * theta_dot, xm_dot, z_dot)
    tip = ca.mtimes(ca.DM(np.asarray(plant.C_tip, float).reshape(1, -1)), xp)
    compensator = None
    if uses_smc:
        compensator = ca.Function(
            f"compensator_{controller}_{plant.name}",
            [x, d, r, on, u_s],
            [xdot, yp, surface],
            ["x", "d", "r", "on", "v"],
            ["xdot", "y", "s"],
        )
        law = smc_control(surface, eta_value, s.a)
        xdot, u = ca.substitute([xdot, u], [u_s], [law])
    rhs = ca.Function(
        f"loop_{controller}_{plant.name}",
        [x, d, r, on],
        [xdot, yp, u, tip],
        ["x", "d", "r", "on"],
        ["xdot", "y", "u", "tip"],
    )
    x0 = np.zeros(sum(sizes))
    x0[labels.index("theta_1") : labels.index("theta_1") + n_theta] = theta_init
    setup = {
        "plant": {
            "name": plant.name,
            "A": A.tolist(),
            "B_u": Bu.reshape(-1, 1).tolist(),
            "B_d": Bd.reshape(-1, 1).tolist(),
            "C": Cp.tolist(),
            "D": np.asarray(plant.D, float).reshape(1, 1).tolist(),
            "C_tip": np.asarray(plant.C_tip, float).reshape(1, -1).tolist(),
            "state_labels": list(plant.state_labels),
            "k_p": plant.k_p,
            "natural_frequencies_rad_s": list(plant.natural_frequencies_rad_s),
        },
        "controller": {
            "variant": controller,
            "theta0": theta_init.tolist(),
            "theta0_source": theta_source,
            "gamma": list(m.gamma),
            "lambda_den": list(m.lambda_den),
            "p0": m.p0,
            "reference_num": list(m.reference_num),
            "reference_den": list(m.reference_den),
            "sign_kp": plant.sign_kp,
            "sign_rho": sign,
            "control_on_s": None,
            "filter_input": m.filter_input,
            "filters_before_on": m.filters_before_on,
            "adaptive": controller in ADAPTIVE_CONTROLLERS,
            "smc": {
                "enabled": uses_smc,
                "lam": s.lam,
                "eta": eta_value,
                "a": s.a,
                "derivative": derivative,
                "derivative_tau": s.derivative_tau,
            },
        },
    }
    return ClosedLoop(controller, plant, rhs, x0, tuple(labels), setup, compensator)
