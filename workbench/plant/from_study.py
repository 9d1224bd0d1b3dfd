"""The study's design and truth plants: from the beam FEM, or from the user's own matrices.

``plant_for(study, "design")``
    ``plant.design_modes`` modes of the beam on the study's mesh (``beam.elements``,
    ``beam.mesh``: the paper's six uniform elements by default), or the ``[plant.design]``
    matrices.
``plant_for(study, "truth")``
    ``plant.truth_modes`` modes of the beam on the converged conforming mesh
    (``plant.truth_mesh = "converged"``, :mod:`workbench.beam.convergence`, refined until the
    first modes change by less than ``plant.truth_tolerance``) or on the study's mesh
    (``"study"``), or the ``[plant.truth]`` matrices.

With modal coordinates :math:`q = \\Phi \\eta`, modal damping :math:`\\zeta` and eq 10,

.. math::

    \\ddot\\eta_i + 2\\zeta\\omega_i\\dot\\eta_i + \\omega_i^2 \\eta_i
        = -\\phi_i^T B_a\\,(u + d), \\qquad
    e_s = \\frac{B_s^T \\Phi \\eta}{\\gamma_s}, \\qquad w(L) = \\Phi_{tip}\\,\\eta .

Plants are cached per study hash; the convergence study is cached per beam. :func:`with_plant` puts
a user's python-control system (or :class:`~workbench.plant.model.Plant`) into a study, so that
every command (simulate, prove, worstcase, the report) verifies that plant.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from workbench.beam.calibrate import effective_study
from workbench.beam.convergence import MAX_ELEMENTS, MeshConvergence, converge_mesh
from workbench.beam.fem import BeamModel
from workbench.beam.modal import check_modes, matrices, modal_analysis
from workbench.errors import ParameterError
from workbench.plant.model import Plant, modal_plant
from workbench.plant.user import plant_from_study_table
from workbench.study.model import Study, study_from_dict

PLANTS = ("design", "truth")
#: The convergence study follows at least this many modes (the issue's "first three").
CONVERGED_MODES = 3

_CACHE: dict[tuple[str, str], Plant] = {}


def _check_which(which: str) -> None:
    if which not in PLANTS:
        raise ParameterError(f"plant must be one of {', '.join(PLANTS)}, got {which!r}")


def truth_convergence(study: Study) -> MeshConvergence | None:
    """The mesh convergence study behind the truth plant (None unless it is the converged beam).

    Raises
    ------
    ParameterError
        When ``plant.truth_tolerance`` is not reached within the finest mesh tried.
    """
    if study.plant.truth is not None or study.plant.truth_mesh != "converged":
        return None
    return converged_mesh(study)


def converged_mesh(study: Study) -> MeshConvergence:
    """The convergence study of the study's patched beam (parameters as used, calibrated or not).

    Follows ``max(3, plant.truth_modes)`` modes to ``plant.truth_tolerance``; cached per beam.
    """
    used = effective_study(study)
    conv = converge_mesh(
        BeamModel.from_study(used),
        modes=max(CONVERGED_MODES, study.plant.truth_modes),
        tolerance=study.plant.truth_tolerance,
    )
    if not conv.converged:
        last = conv.levels[-1]
        raise ParameterError(
            f"plant.truth_tolerance must be reachable within {MAX_ELEMENTS} elements, got "
            f"{study.plant.truth_tolerance:g} (the last refinement changed the frequencies by "
            f"{max(last.change or (float('nan'),)):.2g})"
        )
    return conv


def beam_plant(study: Study, which: str) -> Plant:
    """The FEM plant of *which* (see the module docstring), ignoring any user matrices."""
    _check_which(which)
    used = effective_study(study)
    model = BeamModel.from_study(used)
    k = study.plant.design_modes if which == "design" else study.plant.truth_modes
    if which == "truth" and study.plant.truth_mesh == "converged":
        model = converged_mesh(study).model(model)
    check_modes(model, k)
    fem = matrices(model)
    res = modal_analysis(model, k, fem=fem)
    phi = res.shapes
    b = -(phi.T @ fem.B_a)
    c_tip = phi[fem.tip_dof, :]
    if study.plant.output == "sensor_voltage":
        if not fem.gamma_s > 0:
            raise ParameterError(
                "beam.patches.sensor must have positive width, length and capacitance for "
                f"plant.output = 'sensor_voltage', got gamma_s = {fem.gamma_s:.3g}"
            )
        c = (phi.T @ fem.B_s) / fem.gamma_s
    else:
        c = c_tip
    return modal_plant(
        name=which,
        omegas=res.omegas,
        zetas=np.full(k, study.plant.damping_ratio),
        b_modal=b,
        c_modal=c,
        c_tip_modal=c_tip,
        output_label=study.plant.output,
    )


def user_plant(study: Study, which: str) -> Plant | None:
    """The plant of the study's ``[plant.design]``/``[plant.truth]`` table (None without one).

    The design model must have order ``2 * plant.design_modes``, the reference model's relative
    degree and its zeros in the open left half-plane; both must be stable with ``k_p != 0``
    (:func:`workbench.plant.user.check_usable`).
    """
    _check_which(which)
    return plant_from_study_table(study.plant, study.mrac, which)


def plant_for(study: Study, which: str) -> Plant:
    """The ``"design"`` or ``"truth"`` plant of *study*.

    Input ``u`` = actuator voltage (eq 10), ``d`` enters with ``u``; output per
    ``plant.output`` (``sensor_voltage``: :math:`e_s = B_s^T q/\\gamma_s`, or
    ``tip_displacement``); ``C_tip`` is always the tip deflection; modal damping
    ``plant.damping_ratio``; parameters as given or calibrated per ``calibration.mode``.
    A ``[plant.design]`` or ``[plant.truth]`` table replaces the beam by its matrices.

    Parameters
    ----------
    study
        The study; plants are cached per :attr:`~workbench.study.model.Study.hash`.
    which
        ``"design"`` or ``"truth"``.

    Returns
    -------
    Plant

    Raises
    ------
    ParameterError
        For another *which*, more modes than the mesh has, a sensor without capacitance, an
        unreachable ``plant.truth_tolerance`` or unusable user matrices.

    Examples
    --------
    >>> import workbench as wb
    >>> plant = wb.plant_for(wb.load_study(), "design")
    >>> plant.state_labels, round(plant.natural_frequencies_rad_s[0], 3)
    (('eta_1', 'eta_1_dot'), 8.828)
    >>> round(wb.plant_for(wb.load_study(), "truth").natural_frequencies_rad_s[0], 3)
    7.941
    """
    _check_which(which)
    key = (study.hash, which)
    if key not in _CACHE:
        if len(_CACHE) > 256:
            _CACHE.clear()
        own = user_plant(study, which)
        _CACHE[key] = own if own is not None else beam_plant(study, which)
    return _CACHE[key]


def design_plant(study: Study) -> Plant:
    """The design model of Section III (``plant.design_modes`` modes, n = 2 by default)."""
    return plant_for(study, "design")


def truth_plant(study: Study) -> Plant:
    """The truth model (``plant.truth_modes`` modes, 3 by default, converged mesh)."""
    return plant_for(study, "truth")


def as_plant(system: Any, *, name: str = "design") -> Plant:
    """A :class:`Plant` from a Plant, a python-control ``StateSpace`` or ``TransferFunction``."""
    if isinstance(system, Plant):
        return system
    import control

    if isinstance(system, control.TransferFunction):
        return Plant.from_transfer_function(system, name=name, field="system")
    return Plant.from_statespace(system, name=name, field="system")


def with_plant(study: Study, which: str, system: Any) -> Study:
    """*study* with its design or truth plant replaced by *system* (validated like a study file).

    Parameters
    ----------
    study
        The study to copy.
    which
        ``"design"`` or ``"truth"``.
    system
        A :class:`~workbench.plant.model.Plant`, a python-control ``StateSpace`` (inputs ``u[, d]``,
        outputs ``y[, tip]``) or a SISO ``TransferFunction``.

    Returns
    -------
    Study
        A new study whose ``[plant.<which>]`` table holds the matrices; its hash differs.

    Raises
    ------
    ParameterError
        When the system is not a usable plant (see :func:`user_plant`).

    Examples
    --------
    >>> import control
    >>> import workbench as wb
    >>> g = control.tf([0.6], [1, 0.16, 64])
    >>> study = wb.with_plant(wb.load_study(), "design", g)
    >>> round(wb.plant_for(study, "design").k_p, 12)
    0.6
    """
    _check_which(which)
    plant = as_plant(system, name=which)
    raw = study.model_dump(mode="python")
    raw["plant"][which] = {
        "A": [list(map(float, row)) for row in np.asarray(plant.A, float)],
        "B": [float(v) for v in np.asarray(plant.B_u, float).ravel()],
        "C": [float(v) for v in np.asarray(plant.C, float).ravel()],
        "B_d": [float(v) for v in np.asarray(plant.B_d, float).ravel()],
        "C_tip": [float(v) for v in np.asarray(plant.C_tip, float).ravel()],
    }
    return study_from_dict(raw)
