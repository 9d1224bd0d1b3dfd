"""The converged mesh against the analytic cantilever and against meshes of another kind."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from workbench.beam.convergence import converge_mesh
from workbench.beam.fem import BeamModel
from workbench.beam.modal import modal_analysis
from workbench.errors import ParameterError
from workbench.study.model import load_study

STUDY = load_study()
TOL = 1e-3
#: beta_i L of a clamped-free Euler-Bernoulli beam (roots of cos x cosh x = -1)
BETA_L = (1.875104068711961, 4.694091132974175, 7.854757438237613)


def test_bare_beam_converges_to_the_analytic_cantilever() -> None:
    beam = STUDY.beam
    conv = converge_mesh(BeamModel.from_study(STUDY, with_patches=False), tolerance=TOL)
    assert conv.converged and not conv.with_patches
    ei = beam.youngs_modulus * beam.width * beam.thickness**3 / 12
    rho_a = beam.density * beam.width * beam.thickness
    analytic = np.array(BETA_L) ** 2 / beam.length**2 * np.sqrt(ei / rho_a)
    np.testing.assert_allclose(conv.final.rad_s, analytic, rtol=TOL)
    # Hermite cubics converge like h^4 (each halving divides the change by about 16)
    changes = [max(level.change) for level in conv.levels[1:]]
    assert all(later < earlier / 8 for earlier, later in zip(changes, changes[1:], strict=False))


def test_patched_beam_matches_a_fine_mesh_of_either_kind() -> None:
    conv = converge_mesh(BeamModel.from_study(STUDY), tolerance=TOL)
    assert conv.converged and max(conv.final.change) < TOL
    assert conv.final.elements > conv.uniform_elements  # the patch-edge nodes were added
    base = BeamModel.from_study(STUDY)
    fine = modal_analysis(replace(base, elements=384, mesh_kind="conforming"), 3).omegas
    np.testing.assert_allclose(conv.final.rad_s, fine, rtol=TOL)
    # a non-conforming uniform mesh converges only like h, but 1200 elements are close enough
    uniform = modal_analysis(BeamModel.from_study(STUDY, elements=1200), 3).omegas
    np.testing.assert_allclose(conv.final.rad_s, uniform, rtol=TOL)
    # the paper's six uniform elements are far off: 11 %, 2 % and 15 %
    six = modal_analysis(BeamModel.from_study(STUDY), 3).omegas
    np.testing.assert_allclose(six / fine - 1, [0.112, 0.019, 0.145], atol=0.003)


def test_the_study_is_cached_per_beam_and_bad_tolerances_are_parameter_errors() -> None:
    model = BeamModel.from_study(STUDY)
    assert converge_mesh(model) is converge_mesh(BeamModel.from_study(STUDY, elements=40))
    unreached = converge_mesh(model, tolerance=1e-6, max_elements=12)
    assert not unreached.converged and len(unreached.levels) == 2
    assert unreached.to_dict()["elements"] == unreached.levels[1].elements == 16
    for bad in (0.0, 1e-9, 0.5, "tight"):
        with pytest.raises(ParameterError, match=r"tolerance must be a number in \[1e-06, 0.1\)"):
            converge_mesh(model, tolerance=bad)  # type: ignore[arg-type]
