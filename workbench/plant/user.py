"""A user's own plant: the constructors from matrices or python-control, and the checks of use.

:class:`UserPlantConstructors` gives :class:`workbench.plant.model.Plant` its
:meth:`~UserPlantConstructors.from_matrices`, :meth:`~UserPlantConstructors.from_statespace` and
:meth:`~UserPlantConstructors.from_transfer_function` (shape and finiteness checked, natural
frequencies and damping ratios from the eigenvalues, :func:`eigen_frequencies`);
:func:`check_usable` says in one line why a plant cannot serve as the design or truth model of a
study (:func:`markov_relative_degree` gives its relative degree and ``k_p``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Self

import numpy as np

from workbench.errors import ParameterError, describe

if TYPE_CHECKING:  # Plant is built on these constructors; its module imports this one
    from workbench.plant.model import Plant


class UserPlantConstructors:
    """The classmethods that build a :class:`~workbench.plant.model.Plant` from a user's model."""

    if TYPE_CHECKING:  # the dataclass Plant supplies the real __init__ (its fields)

        def __init__(self, **fields: Any) -> None: ...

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
    ) -> Self:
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
    def from_statespace(cls, sys: Any, *, name: str = "design", field: str = "sys") -> Self:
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
    def from_transfer_function(cls, tf: Any, *, name: str = "design", field: str = "tf") -> Self:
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


def markov_relative_degree(plant: Plant, rtol: float = 1e-9) -> tuple[int | None, float]:
    """Relative degree and high-frequency gain from the Markov parameters :math:`C A^{k-1} B`.

    The first :math:`k \\le n` with :math:`|C A^{k-1} B| > rtol\\,\\|C\\|\\|A\\|^{k-1}\\|B\\|`
    is the relative degree and that parameter is :math:`k_p`; ``(None, 0.0)`` when every one
    vanishes (a zero transfer function).
    """
    A = np.asarray(plant.A, float)
    b = np.asarray(plant.B_u, float).reshape(-1, 1)
    c = np.asarray(plant.C, float).reshape(1, -1)
    norm_a = max(float(np.linalg.norm(A, 2)), 1e-300)
    size = float(np.linalg.norm(b) * np.linalg.norm(c))
    v = b
    for k in range(1, A.shape[0] + 1):
        markov = float((c @ v).item())
        if abs(markov) > rtol * size * norm_a ** (k - 1):
            return k, markov
        v = A @ v
    return None, 0.0


def check_usable(
    plant: Plant,
    *,
    field: str,
    order: int | None = None,
    relative_degree: int | None = None,
    minimum_phase: bool = False,
) -> None:
    """One-line ParameterError naming *field* when *plant* cannot serve a study.

    Every plant must be stable (``A`` Hurwitz) with a non-zero transfer function
    (:math:`k_p \\ne 0`). The design model of the MRAC must also have the controller's order
    *order*, the reference model's *relative_degree* and, with *minimum_phase*, its zeros in
    the open left half-plane (the matching of eqs 14-21 cancels them).
    """
    n = plant.n_states
    if order is not None and n != order:
        raise ParameterError(
            f"{field}.A must be {order}x{order} (n = 2 x plant.design_modes, the order the MRAC "
            f"is built for), got {n}x{n}"
        )
    poles = np.linalg.eigvals(np.asarray(plant.A, float))
    if np.any(poles.real >= 0):
        worst = poles[np.argmax(poles.real)]
        raise ParameterError(
            f"{field}.A must be Hurwitz (a stable plant, every eigenvalue with negative real "
            f"part), got an eigenvalue {complex(worst):.4g}"
        )
    degree, k_p = markov_relative_degree(plant)
    if degree is None:
        raise ParameterError(
            f"{field} must have a non-zero transfer function (k_p != 0), got C A^k B = 0 "
            f"for k < {n}"
        )
    if relative_degree is not None and degree != relative_degree:
        raise ParameterError(
            f"{field} must have relative degree {relative_degree} (the MRAC's n* = that of "
            f"mrac.reference_num/reference_den), got {degree} (k_p = C A^{degree - 1} B = "
            f"{k_p:.4g})"
        )
    if minimum_phase:
        num = plant.transfer_function.num
        zeros = np.roots(num) if len(num) > 1 else np.zeros(0)
        bad = [z for z in zeros if z.real >= 0]
        if bad:
            raise ParameterError(
                f"{field} must be minimum phase (zeros in the open left half-plane, which the "
                f"MRAC cancels), got a zero at {complex(bad[0]):.4g}"
            )
