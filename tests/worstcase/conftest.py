"""Fixtures: a closed loop with a known impulse response, and a small study."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Any

import casadi as ca
import numpy as np
import pytest

from workbench.plant.model import modal_plant
from workbench.study.model import load_study, with_overrides


@dataclass(frozen=True, eq=False)
class FakeLoop:
    """ClosedLoop-shaped: a one-mode plant under u = -k y (or an adaptive gain)."""

    controller: str
    plant: Any
    rhs: ca.Function
    x0: np.ndarray
    state_labels: tuple[str, ...]
    setup: dict[str, Any] = field(default_factory=dict)

    @property
    def n_states(self) -> int:
        return int(np.asarray(self.x0).size)


def second_order_loop(
    omega: float = 6.0,
    zeta: float = 0.05,
    b: float = 2.0,
    c: float = 0.5,
    k: float = 1.0,
    adaptive: bool = False,
) -> FakeLoop:
    """xdd + 2 zeta omega xd + omega^2 x = b (u + d), y = c x, u = -theta y.

    Fixed: theta = k (constant state). Adaptive: theta_dot = y^2 (gain grows with the output).
    """
    plant = modal_plant(
        name="design",
        omegas=np.array([omega]),
        zetas=np.array([zeta]),
        b_modal=np.array([b]),
        c_modal=np.array([c]),
        c_tip_modal=np.array([1.0]),
        output_label="y",
    )
    x = ca.SX.sym("x", 3)
    d, r, on = ca.SX.sym("d"), ca.SX.sym("r"), ca.SX.sym("on")
    y = c * x[0]
    u = -on * x[2] * y
    theta_dot = on * y**2 if adaptive else 0 * y
    xdot = ca.vertcat(x[1], -(omega**2) * x[0] - 2 * zeta * omega * x[1] + b * (u + d), theta_dot)
    rhs = ca.Function(
        "rhs", [x, d, r, on], [xdot, y, u, x[0]], ["x", "d", "r", "on"], ["xdot", "y", "u", "tip"]
    )
    return FakeLoop(
        controller="mrac" if adaptive else "fixed",
        plant=plant,
        rhs=rhs,
        x0=np.array([0.0, 0.0, k]),
        state_labels=("eta_1", "eta_1_dot", "theta_1"),
        setup={"controller": {"variant": "fake", "k": k}, "theta_star": [k]},
    )


def closed_form(omega: float, zeta: float, b: float, c: float, k: float) -> tuple[float, float]:
    """Closed-loop (sigma, omega_d, gain) of h(t) = gain e^{-sigma t} sin(omega_d t)."""
    wn2 = omega**2 + b * c * k
    sigma = zeta * omega
    return sigma, math.sqrt(wn2 - sigma**2)


def l1_closed_form(omega: float, zeta: float, b: float, c: float, k: float, T: float) -> float:
    """int_0^T |h| for h = (b c / w_d) e^{-s t} sin(w_d t), summed over half periods."""
    sigma, wd = closed_form(omega, zeta, b, c, k)
    gain = b * c / wd
    half = math.pi / wd
    total, j = 0.0, 0
    while (j + 1) * half <= T:
        total += (
            math.exp(-sigma * j * half) * wd / (sigma**2 + wd**2) * (1 + math.exp(-sigma * half))
        )
        j += 1
    a = j * half  # remaining partial half period [a, T], sin has one sign there

    # int e^{-s t} sin(w t) dt = -e^{-s t} (s sin(w t) + w cos(w t)) / (s^2 + w^2)
    def prim(t: float) -> float:
        return (
            -math.exp(-sigma * t)
            * (sigma * math.sin(wd * t) + wd * math.cos(wd * t))
            / (sigma**2 + wd**2)
        )

    total += abs(prim(T) - prim(a))
    return gain * total


def rk4_mapaccum(loop: Any, *, dt: float, n_steps: int) -> ca.Function:
    """Test-only RK4 mapaccum with the interface of workbench.sim.simulate.rk4_simulator."""
    n = loop.rhs.size1_in(0)
    x = ca.MX.sym("x", n)
    d, r, on = ca.MX.sym("d"), ca.MX.sym("r"), ca.MX.sym("on")

    def f(z: Any) -> Any:
        return loop.rhs(x=z, d=d, r=r, on=on)["xdot"]

    k1 = f(x)
    k2 = f(x + dt / 2 * k1)
    k3 = f(x + dt / 2 * k2)
    k4 = f(x + dt * k3)
    xn = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    out = loop.rhs(x=xn, d=d, r=r, on=on)
    step = ca.Function(
        "step",
        [x, d, r, on],
        [xn, out["y"], out["u"], out["tip"]],
        ["x", "d", "r", "on"],
        ["xn", "y", "u", "tip"],
    )
    acc = step.mapaccum("acc", n_steps, ["x"], ["xn"])
    x0 = ca.MX.sym("x0", n)
    dd, rr, oo = (ca.MX.sym(name, 1, n_steps) for name in ("d", "r", "on"))
    res = acc(x0, dd, rr, oo)
    return ca.Function(
        "sim", [x0, dd, rr, oo], list(res), ["x0", "d", "r", "on"], ["x", "y", "u", "tip"]
    )


@pytest.fixture(scope="session")
def small_study() -> Any:
    return with_overrides(load_study(), {"worstcase.horizon": 2.0, "worstcase.grid": 0.01})


@pytest.fixture(scope="session")
def fake() -> SimpleNamespace:
    """The helpers above, for tests (conftest is not importable under importlib mode)."""
    return SimpleNamespace(
        loop=second_order_loop, closed_form=closed_form, l1=l1_closed_form, rk4=rk4_mapaccum
    )
