"""Finite-element Euler-Bernoulli beam with bonded PZT patches (paper Section II).

Modules: :mod:`~workbench.beam.piezo` (eqs 1-6, composite section), :mod:`~workbench.beam.mesh`
(nodes and uniform pieces), :mod:`~workbench.beam.fem` (Hermite elements, symbolic and sparse
assembly), :mod:`~workbench.beam.modal` (natural frequencies and mode shapes),
:mod:`~workbench.beam.convergence` (the converged mesh of the truth plant),
:mod:`~workbench.beam.sensitivity` (AD derivatives of the frequencies),
:mod:`~workbench.beam.calibrate` (one-parameter fits), :mod:`~workbench.beam.modes` (the
``workbench modes`` command) and :mod:`~workbench.bench.beam`.

Table III, compared honestly (``workbench modes``):

* Tables I and II as printed give a bare fundamental of 1.2104 Hz (the hand formula
  :math:`1.8751^2/(2\\pi L^2)\\sqrt{EI/\\rho A}`), 20.5 % below the printed 1.5225 Hz; all three
  bare modes are 20-21 % low. One parameter alone reproduces the bare column to 0.52 % rms (the
  printed mode ratios are not those of a uniform cantilever): thickness 1.264 mm instead of 1 mm,
  or E = 112 GPa, or L = 0.735 m, or rho = 1685 kg/m^3.
* Table III's bare mode 2 is printed as 60.085 rad/s and 9.5286 Hz; 60.085 rad/s is 9.563 Hz.
  Targets use the rad/s column, which is otherwise consistent.
* With the wafers of Table II (2.53 mm of PZT on 1 mm of aluminium) the first mode rises and the
  second falls, unlike Table III where all three rise by 4-7 %; on the paper's six-element mesh
  the element holding the patches is much too stiff (f1 1.405 Hz against 1.264 Hz converged on a
  mesh with nodes at the patch edges).
"""

from typing import TYPE_CHECKING

from workbench._lazy import lazy_exports

__all__ = [
    "BeamModel",
    "FemMatrices",
    "symbolic_fem",
    "dense_matrices",
    "sparse_matrices",
    "Mesh",
    "Modes",
    "modal_analysis",
    "deflection",
    "MeshConvergence",
    "MeshLevel",
    "converge_mesh",
    "frequency_sensitivity",
    "Fit",
    "effective_study",
    "single_parameter_fits",
    "table3_inconsistencies",
]

if TYPE_CHECKING:  # for type checkers and editors; at run time names load on first use
    from workbench.beam.calibrate import Fit, effective_study, single_parameter_fits
    from workbench.beam.convergence import MeshConvergence, MeshLevel, converge_mesh
    from workbench.beam.fem import (
        BeamModel,
        FemMatrices,
        dense_matrices,
        sparse_matrices,
        symbolic_fem,
    )
    from workbench.beam.mesh import Mesh
    from workbench.beam.modal import Modes, deflection, modal_analysis
    from workbench.beam.modes import table3_inconsistencies
    from workbench.beam.sensitivity import frequency_sensitivity

__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "BeamModel": "workbench.beam.fem",
        "FemMatrices": "workbench.beam.fem",
        "symbolic_fem": "workbench.beam.fem",
        "dense_matrices": "workbench.beam.fem",
        "sparse_matrices": "workbench.beam.fem",
        "Mesh": "workbench.beam.mesh",
        "Modes": "workbench.beam.modal",
        "modal_analysis": "workbench.beam.modal",
        "deflection": "workbench.beam.modal",
        "MeshConvergence": "workbench.beam.convergence",
        "MeshLevel": "workbench.beam.convergence",
        "converge_mesh": "workbench.beam.convergence",
        "frequency_sensitivity": "workbench.beam.sensitivity",
        "Fit": "workbench.beam.calibrate",
        "effective_study": "workbench.beam.calibrate",
        "single_parameter_fits": "workbench.beam.calibrate",
        "table3_inconsistencies": "workbench.beam.modes",
    },
)
