"""The low-order plant: a modally truncated, damped beam seen from the actuator voltage.

.. math::

    \\dot x = A x + B_u u + B_d d, \\qquad y = C x + D u, \\qquad y_{tip} = C_{tip} x

with ``d`` entering with ``u`` (eq 11, :math:`y_p = G_p(s)(u_p + d)`, so ``B_d = B_u``).
A plant is immutable. :func:`modal_plant` builds one from modal data (the FEM-based builders of
:mod:`workbench.plant.from_study` call it); :meth:`Plant.from_matrices`,
:meth:`Plant.from_statespace` and
:meth:`Plant.from_transfer_function` take a user's own model (:mod:`workbench.plant.user`, which
also holds :func:`~workbench.plant.user.check_usable`: why a plant cannot serve as the design or
truth model of a study), and :func:`plant_from_study_table` builds and checks the plant of a
study's ``[plant.design]``/``[plant.truth]`` table.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any

import casadi as ca
import numpy as np

from workbench.plant.user import UserPlantConstructors, check_usable


@dataclass(frozen=True)
class TransferFunction:
    """SISO transfer function num(s)/den(s), coefficients highest power first, den monic."""

    num: tuple[float, ...]
    den: tuple[float, ...]

    @property
    def high_frequency_gain(self) -> float:
        """k_p: the leading coefficient of num (den is monic)."""
        return float(self.num[0])

    @property
    def relative_degree(self) -> int:
        return len(self.den) - len(self.num)

    def __call__(self, s: complex | np.ndarray) -> Any:
        return np.polyval(self.num, s) / np.polyval(self.den, s)


@dataclass(frozen=True, eq=False)
class Plant(UserPlantConstructors):
    """Linear plant with labelled states; ``name`` is ``"design"`` or ``"truth"``.

    Build one from the study (:func:`workbench.plant.from_study.plant_for`), from matrices
    (:meth:`from_matrices`) or from python-control (:meth:`from_statespace`,
    :meth:`from_transfer_function`); :meth:`to_statespace` goes back.

    Examples
    --------
    >>> import control
    >>> import workbench as wb
    >>> plant = wb.Plant.from_transfer_function(control.tf([0.6], [1, 0.16, 64]))
    >>> plant.transfer_function.relative_degree, round(plant.natural_frequencies_rad_s[0], 9)
    (2, 8.0)
    >>> wb.Plant.from_statespace(plant.to_statespace()).A.tolist() == plant.A.tolist()
    True
    """

    name: str
    A: np.ndarray
    B_u: np.ndarray
    B_d: np.ndarray
    C: np.ndarray
    D: np.ndarray
    C_tip: np.ndarray
    state_labels: tuple[str, ...]
    output_label: str
    natural_frequencies_rad_s: tuple[float, ...]
    damping_ratios: tuple[float, ...]

    @property
    def n_states(self) -> int:
        return int(self.A.shape[0])

    def to_casadi(self) -> ca.Function:
        """CasADi Function ``plant(x, u, d) -> (xdot, y, tip)``."""
        x = ca.SX.sym("x", self.n_states)
        u = ca.SX.sym("u")
        d = ca.SX.sym("d")
        A, Bu, Bd = ca.DM(self.A), ca.DM(self.B_u), ca.DM(self.B_d)
        xdot = A @ x + Bu * u + Bd * d
        y = ca.DM(self.C) @ x + ca.DM(self.D) * u
        tip = ca.DM(self.C_tip) @ x
        return ca.Function(
            f"plant_{self.name}", [x, u, d], [xdot, y, tip], ["x", "u", "d"], ["xdot", "y", "tip"]
        )

    def to_statespace(self) -> Any:
        """python-control ``StateSpace`` with inputs (u, d) and outputs (y, tip)."""
        import control

        B = np.hstack([self.B_u.reshape(-1, 1), self.B_d.reshape(-1, 1)])
        C = np.vstack([self.C.reshape(1, -1), self.C_tip.reshape(1, -1)])
        D = np.array([[float(self.D.ravel()[0]), 0.0], [0.0, 0.0]])
        return control.ss(
            self.A,
            B,
            C,
            D,
            inputs=["u", "d"],
            outputs=[self.output_label, "tip"],
            states=list(self.state_labels),
            name=f"plant_{self.name}",
        )

    @cached_property
    def transfer_function(self) -> TransferFunction:
        """G_p(s) = k_p Z_p(s)/R_p(s) from u to y, by Leverrier-free exact modal sums."""
        return statespace_to_tf(self.A, self.B_u, self.C, self.D)

    @property
    def k_p(self) -> float:
        return self.transfer_function.high_frequency_gain

    @property
    def sign_kp(self) -> int:
        return 1 if self.k_p > 0 else -1

    @property
    def poles(self) -> np.ndarray:
        return np.linalg.eigvals(self.A)

    @property
    def dc_gain(self) -> float:
        tf = self.transfer_function
        return float(tf.num[-1] / tf.den[-1])

    def _repr_html_(self) -> str:
        from workbench.notebook import html_table

        hz = ", ".join(f"{w / (2 * np.pi):.6g}" for w in self.natural_frequencies_rad_s)
        zeta = ", ".join(f"{z:.4g}" for z in self.damping_ratios)
        return html_table(
            [
                ("plant", self.name),
                ("states", self.n_states),
                ("output", self.output_label),
                ("natural frequencies (Hz)", hz),
                ("damping ratios", zeta),
                ("k_p (high-frequency gain)", self.k_p),
                ("DC gain", self.dc_gain),
                ("relative degree", self.transfer_function.relative_degree),
            ]
        )

    def summary(self) -> dict[str, Any]:
        tf = self.transfer_function
        poles = self.poles
        order = np.argsort(np.abs(poles.imag))
        return {
            "name": self.name,
            "states": list(self.state_labels),
            "output": self.output_label,
            "k_p": self.k_p,
            "sign_kp": self.sign_kp,
            "relative_degree": tf.relative_degree,
            "num": list(tf.num),
            "den": list(tf.den),
            "dc_gain": self.dc_gain,
            "poles": [[float(p.real), float(p.imag)] for p in poles[order]],
            "natural_frequencies_rad_s": list(self.natural_frequencies_rad_s),
            "damping_ratios": list(self.damping_ratios),
        }


def statespace_to_tf(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, rtol: float = 1e-10
) -> TransferFunction:
    """SISO transfer function of (A, B, C, D), numerator trimmed of negligible leading terms.

    den = det(sI - A) from the eigenvalues; num = C adj(sI - A) B + D den, obtained from
    det(sI - A + B C) - det(sI - A) (the matrix determinant lemma), which is exact for SISO.
    """
    A = np.atleast_2d(np.asarray(A, float))
    b = np.asarray(B, float).reshape(-1, 1)
    c = np.asarray(C, float).reshape(1, -1)
    d = float(np.asarray(D, float).ravel()[0]) if np.size(D) else 0.0
    den = np.real(np.poly(np.linalg.eigvals(A)))
    # scale the rank-one perturbation to the size of A so the difference of the two
    # characteristic polynomials does not lose the numerator to cancellation
    size = np.linalg.norm(b) * np.linalg.norm(c)
    alpha = (max(float(np.linalg.norm(A)), 1.0) / float(size)) if size > 0 else 1.0
    den_closed = np.real(np.poly(np.linalg.eigvals(A - alpha * (b @ c))))
    num = (den_closed - den) / alpha  # C adj(sI-A) B, padded to n+1 coefficients
    num = num + d * den
    scale = max(float(np.max(np.abs(num))), 1e-300)
    first = 0
    while first < len(num) - 1 and abs(num[first]) <= rtol * scale:
        first += 1
    num = num[first:]
    return TransferFunction(tuple(float(v) for v in num), tuple(float(v) for v in den))


def modal_plant(
    *,
    name: str,
    omegas: np.ndarray,
    zetas: np.ndarray,
    b_modal: np.ndarray,
    c_modal: np.ndarray,
    c_tip_modal: np.ndarray,
    output_label: str,
) -> Plant:
    """Plant from modal data: per mode ``eta'' + 2 zeta w eta' + w^2 eta = b u``, ``y = c eta``.

    State order ``[eta_1, eta_1_dot, eta_2, eta_2_dot, ...]``.
    """
    k = len(omegas)
    A = np.zeros((2 * k, 2 * k))
    B = np.zeros((2 * k, 1))
    C = np.zeros((1, 2 * k))
    Ct = np.zeros((1, 2 * k))
    labels: list[str] = []
    for i in range(k):
        A[2 * i, 2 * i + 1] = 1.0
        A[2 * i + 1, 2 * i] = -(omegas[i] ** 2)
        A[2 * i + 1, 2 * i + 1] = -2.0 * zetas[i] * omegas[i]
        B[2 * i + 1, 0] = b_modal[i]
        C[0, 2 * i] = c_modal[i]
        Ct[0, 2 * i] = c_tip_modal[i]
        labels += [f"eta_{i + 1}", f"eta_{i + 1}_dot"]
    return Plant(
        name=name,
        A=A,
        B_u=B,
        B_d=B.copy(),
        C=C,
        D=np.zeros((1, 1)),
        C_tip=Ct,
        state_labels=tuple(labels),
        output_label=output_label,
        natural_frequencies_rad_s=tuple(float(w) for w in omegas),
        damping_ratios=tuple(float(z) for z in zetas),
    )


def plant_from_study_table(options: Any, mrac: Any, which: str) -> Plant | None:
    """The plant of a study's ``[plant.design]``/``[plant.truth]`` table, checked for use.

    *options* is the study's ``plant`` section (:class:`workbench.study.model.PlantOptions`), *mrac*
    its ``mrac`` section; None when the table is absent. Every such plant must be stable with
    ``k_p != 0``; the design model must also have order ``2 * plant.design_modes``, the
    reference model's relative degree and its zeros in the open left half-plane
    (:func:`check_usable`). Study loading calls this, so bad matrices fail at load.
    """
    spec = getattr(options, which)
    if spec is None:
        return None
    field = f"plant.{which}"
    plant = Plant.from_matrices(
        name=which, A=spec.A, B=spec.B, C=spec.C, B_d=spec.B_d, C_tip=spec.C_tip, field=field
    )
    design = which == "design"
    check_usable(
        plant,
        field=field,
        order=2 * options.design_modes if design else None,
        relative_degree=len(mrac.reference_den) - len(mrac.reference_num) if design else None,
        minimum_phase=design,
    )
    return plant
