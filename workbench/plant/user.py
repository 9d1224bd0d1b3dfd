"""A user's own plant in a study: why a plant cannot serve, and the plant of a study's table.

:func:`check_usable` says in one line why a plant cannot serve as the design or truth model of a
study (:func:`markov_relative_degree` gives its relative degree and ``k_p``), and
:func:`plant_from_study_table` builds and checks the plant of a study's
``[plant.design]``/``[plant.truth]`` table. The constructors from matrices or python-control are
on the class, :meth:`workbench.plant.model.Plant.from_matrices` and its siblings.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from workbench.errors import ParameterError
from workbench.plant.model import Plant

__all__ = ["check_usable", "markov_relative_degree", "plant_from_study_table"]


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
