"""Modal analysis: AD sensitivities, sparse against dense, mode counts, normalisation."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.beam.fem import BeamModel, sparse_matrices
from workbench.beam.modal import eigen, modal_analysis
from workbench.beam.sensitivity import frequency_sensitivity
from workbench.errors import ParameterError
from workbench.study.model import load_study

STUDY = load_study()

SENSITIVE = [
    "beam.thickness",
    "beam.youngs_modulus",
    "beam.length",
    "beam.density",
    "beam.width",
    "beam.patches.actuator.thickness",
    "beam.patches.actuator.start",
    "beam.patches.sensor.density",
]


def test_ad_frequency_derivatives_match_central_differences() -> None:
    model = BeamModel.from_study(STUDY)
    w, dw = frequency_sensitivity(model, 3, SENSITIVE)
    for j, name in enumerate(SENSITIVE):
        p = model.value(name)
        step = 1e-4 * p
        wp = modal_analysis(model.with_value(name, p + step), 3).omegas
        wm = modal_analysis(model.with_value(name, p - step), 3).omegas
        fd = (wp - wm) / (2 * step)
        # relative to the frequency per relative change of the parameter (FD truncation ~1e-8)
        np.testing.assert_allclose(dw[:, j] * p / w, fd * p / w, rtol=0, atol=1e-6, err_msg=name)


def test_bare_beam_derivatives_follow_the_scaling_laws() -> None:
    # omega ~ T sqrt(E / rho) / L^2 for a uniform beam: exact logarithmic derivatives 1, 1/2, -2
    model = BeamModel.from_study(STUDY, with_patches=False)
    names = ["beam.thickness", "beam.youngs_modulus", "beam.length", "beam.density"]
    w, dw = frequency_sensitivity(model, 3, names)
    values = np.array([model.value(n) for n in names])
    np.testing.assert_allclose(dw * values / w[:, None], [[1, 0.5, -2, -0.5]] * 3, atol=1e-8)


def test_sparse_and_dense_eigensolvers_agree() -> None:
    fem = sparse_matrices(BeamModel.from_study(STUDY, elements=150))
    ws, vs = eigen(fem.M, fem.K, 4, method="sparse")
    wd, vd = eigen(fem.M.toarray(), fem.K.toarray(), 4, method="dense")
    # round-off of a 300-dof beam (eigenvalue spread ~1e10) allows ~1e-8 in the first mode
    np.testing.assert_allclose(ws, wd, rtol=5e-8)
    overlap = np.abs(np.einsum("ik,ik->k", vs, fem.M @ vd))
    np.testing.assert_allclose(overlap, 1.0, atol=1e-7)


def test_modes_are_mass_normalised_with_a_positive_tip() -> None:
    model = BeamModel.from_study(STUDY)
    res = modal_analysis(model, 4)
    fem = sparse_matrices(model)
    np.testing.assert_allclose(res.shapes.T @ fem.M @ res.shapes, np.eye(4), atol=1e-10)
    assert np.all(res.shapes[model.tip_dof] > 0)


def test_more_modes_than_the_mesh_has_is_a_parameter_error() -> None:
    model = BeamModel.from_study(STUDY, elements=1)
    assert len(modal_analysis(model, 2).omegas) == 2
    with pytest.raises(ParameterError, match=r"modes must be <= 2 .*got 3"):
        modal_analysis(model, 3)
    with pytest.raises(ParameterError, match="modes must be an integer >= 1"):
        modal_analysis(model, 0)
