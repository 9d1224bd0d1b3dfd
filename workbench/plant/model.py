"""The low-order plant: a modally truncated, damped beam seen from the actuator voltage.

.. math::

    \\dot x = A x + B_u u + B_d d, \\qquad y = C x + D u, \\qquad y_{tip} = C_{tip} x

with ``d`` entering with ``u`` (eq 11, :math:`y_p = G_p(s)(u_p + d)`, so ``B_d = B_u``).
A plant is immutable. :func:`modal_plant` builds one from modal data (the FEM-based builders of
:mod:`workbench.plant.from_study` call it); the constructors on the class,
:meth:`Plant.from_matrices`, :meth:`Plant.from_statespace` and :meth:`Plant.from_transfer_function`,
take a user's own model (shape and finiteness checked, natural frequencies and damping ratios
from the eigenvalues, :func:`eigen_frequencies`). Whether such a plant can serve as the design or
truth model of a study is :mod:`workbench.plant.user`'s concern, which imports this module.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any

import casadi as ca
import numpy as np

from workbench.errors import ParameterError, describe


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
class Plant:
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

    @classmethod
    def from_matrices(
        cls,
        *,
        name: str,
        A: Any,
        B: Any,
        C: Any,
        B_d: Any = None,
        C_tip: Any = None,
        output_label: str = "y",
        state_labels: Any = None,
        field: str = "plant",
    ) -> Plant:
        """A plant from its matrices (strictly proper, ``D = 0``), checked for shape.

        Parameters
        ----------
        name
            ``"design"`` or ``"truth"`` (names the CasADi Functions and results).
        A, B, C
            ``n x n``, ``n`` entries (a column), ``n`` entries (a row); nested lists or arrays.
        B_d, C_tip
            Disturbance input (default ``B``: ``d`` enters with ``u``, eq 11) and the row of
            the ``tip`` output (default ``C``: without one, ``tip`` repeats ``y``).
        output_label
            Name of the output ``y``.
        state_labels
            One label per state (default ``x_1 .. x_n``).
        field
            Prefix of the error messages, e.g. ``plant.design`` for a study's table.

        Returns
        -------
        Plant
            Natural frequencies and damping ratios from the eigenvalues of ``A``
            (:func:`eigen_frequencies`).

        Raises
        ------
        ParameterError
            A non-square or non-finite ``A``, or vectors whose length is not ``n``.
        """
        a = _finite_array(A, f"{field}.A")
        if a.ndim != 2 or a.shape[0] != a.shape[1] or a.shape[0] == 0:
            raise ParameterError(
                f"{field}.A must be a square n x n matrix, got shape {describe(a.shape)}"
            )
        n = a.shape[0]
        vectors: dict[str, np.ndarray] = {}
        for key, value, default in (
            ("B", B, None),
            ("C", C, None),
            ("B_d", B_d, "B"),
            ("C_tip", C_tip, "C"),
        ):
            if value is None and default is not None:
                vectors[key] = vectors[default]
                continue
            v = _finite_array(value, f"{field}.{key}")
            if v.size != n or (v.ndim == 2 and 1 not in v.shape) or v.ndim > 2:
                raise ParameterError(
                    f"{field}.{key} must have n = {n} entries (A is {n}x{n}), "
                    f"got shape {describe(v.shape)}"
                )
            vectors[key] = v.reshape(-1)
        labels = (
            tuple(f"x_{i + 1}" for i in range(n))
            if state_labels is None
            else tuple(str(x) for x in state_labels)
        )
        if len(labels) != n:
            raise ParameterError(
                f"{field}.state_labels must have n = {n} entries, got {len(labels)}"
            )
        omegas, zetas = eigen_frequencies(a)
        return cls(
            name=name,
            A=a.copy(),
            B_u=vectors["B"].reshape(n, 1).copy(),
            B_d=vectors["B_d"].reshape(n, 1).copy(),
            C=vectors["C"].reshape(1, n).copy(),
            D=np.zeros((1, 1)),
            C_tip=vectors["C_tip"].reshape(1, n).copy(),
            state_labels=labels,
            output_label=output_label,
            natural_frequencies_rad_s=tuple(float(w) for w in omegas),
            damping_ratios=tuple(float(z) for z in zetas),
        )

    @classmethod
    def from_statespace(cls, sys: Any, *, name: str = "design", field: str = "sys") -> Plant:
        """A plant from a python-control ``StateSpace`` (the inverse of :meth:`to_statespace`).

        Inputs ``(u)`` or ``(u, d)``, outputs ``(y)`` or ``(y, tip)``, by position; ``D`` must be
        zero (a strictly proper plant). With one input ``d`` enters with ``u``; with one output
        ``tip`` repeats ``y``. State and output labels are kept.

        Examples
        --------
        >>> import control
        >>> from workbench.plant.model import Plant
        >>> g = control.ss([[0, 1], [-64, -0.16]], [[0], [-0.3]], [[-2, 0]], [[0]])
        >>> round(Plant.from_statespace(g).k_p, 12)
        0.6

        Raises
        ------
        ParameterError
            Not a state-space system, more than two inputs or outputs, ``D != 0``, or the
            shape errors of :meth:`from_matrices`.
        """
        if not all(hasattr(sys, key) for key in ("A", "B", "C", "D")):
            raise ParameterError(
                f"{field} must be a python-control StateSpace (with A, B, C, D), "
                f"got {type(sys).__name__}"
            )
        B, C, D = (np.atleast_2d(np.asarray(getattr(sys, k), float)) for k in ("B", "C", "D"))
        if B.shape[1] not in (1, 2) or C.shape[0] not in (1, 2):
            raise ParameterError(
                f"{field} must have inputs (u) or (u, d) and outputs (y) or (y, tip), got "
                f"{B.shape[1]} inputs and {C.shape[0]} outputs"
            )
        if D.size and np.any(D != 0):
            raise ParameterError(
                f"{field}.D must be 0 (a strictly proper plant), got {describe(D.tolist())}"
            )
        states = list(getattr(sys, "state_labels", []) or [])
        outputs = list(getattr(sys, "output_labels", []) or [])
        label = outputs[0] if outputs and not str(outputs[0]).startswith("y[") else "y"
        return cls.from_matrices(
            name=name,
            A=sys.A,
            B=B[:, 0],
            C=C[0, :],
            B_d=B[:, 1] if B.shape[1] == 2 else None,
            C_tip=C[1, :] if C.shape[0] == 2 else None,
            output_label=label,
            state_labels=states if len(states) == B.shape[0] else None,
            field=field,
        )

    @classmethod
    def from_transfer_function(cls, tf: Any, *, name: str = "design", field: str = "tf") -> Plant:
        """A plant from a SISO python-control ``TransferFunction`` (strictly proper).

        The realisation is python-control's ``tf2ss`` (controllable canonical form); ``d``
        enters with ``u`` and ``tip`` repeats ``y``.

        Raises
        ------
        ParameterError
            Not a SISO transfer function, or not strictly proper.
        """
        import control

        if not isinstance(tf, control.TransferFunction) or (tf.ninputs, tf.noutputs) != (1, 1):
            raise ParameterError(
                f"{field} must be a SISO python-control TransferFunction, got {type(tf).__name__}"
            )
        num = np.trim_zeros(np.atleast_1d(np.asarray(tf.num[0][0], float)), "f")
        den = np.trim_zeros(np.atleast_1d(np.asarray(tf.den[0][0], float)), "f")
        if len(num) >= len(den):
            raise ParameterError(
                f"{field} must be strictly proper (degree of num < degree of den), got "
                f"degrees {len(num) - 1} and {len(den) - 1}"
            )
        return cls.from_statespace(control.tf2ss(tf), name=name, field=field)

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


def eigen_frequencies(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Natural frequencies :math:`|\\lambda|` and damping ratios :math:`-\\Re\\lambda/|\\lambda|`.

    One entry per complex pair (the eigenvalue with positive imaginary part) and per real
    eigenvalue, ascending in frequency.
    """
    lam = np.linalg.eigvals(np.atleast_2d(np.asarray(A, float)))
    scale = max(float(np.max(np.abs(lam))), 1e-300) if lam.size else 1.0
    keep = lam[(lam.imag > 1e-12 * scale) | (np.abs(lam.imag) <= 1e-12 * scale)]
    omegas = np.abs(keep)
    zetas = np.where(omegas > 0, -keep.real / np.where(omegas > 0, omegas, 1.0), 1.0)
    order = np.argsort(omegas, kind="stable")
    return omegas[order], zetas[order]


def _finite_array(value: Any, field: str) -> np.ndarray:
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(
            f"{field} must be an array of numbers, got {describe(value)}"
        ) from None
    if not np.all(np.isfinite(a)):
        raise ParameterError(f"{field} must hold finite numbers, got {describe(a.tolist())}")
    return a
