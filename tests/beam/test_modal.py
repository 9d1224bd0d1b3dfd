"""Modal analysis: AD sensitivities, sparse against dense, mode counts, the design/truth plants."""

from __future__ import annotations

import casadi as ca
import control
import numpy as np
import pytest

from workbench.beam.fem import BeamModel, sparse_matrices
from workbench.beam.modal import (
    design_plant,
    eigen,
    modal_analysis,
    plant_for,
    truth_plant,
)
from workbench.beam.sensitivity import frequency_sensitivity
from workbench.errors import ParameterError
from workbench.study import load_study, with_overrides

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


def test_design_plant_transfer_function_matches_python_control() -> None:
    for plant in (design_plant(STUDY), truth_plant(STUDY)):
        g = control.ss2tf(plant.A, plant.B_u, plant.C, plant.D)
        den = np.asarray(g.den[0][0], float)
        num = np.asarray(g.num[0][0], float) / den[0]
        tf = plant.transfer_function
        np.testing.assert_allclose(tf.den, den / den[0], rtol=1e-9)
        np.testing.assert_allclose(tf.num, num[-len(tf.num) :], rtol=1e-7)
        assert np.all(np.abs(num[: -len(tf.num)]) <= 1e-9 * np.abs(num).max())
        assert tf.relative_degree == 2
        # relative degree 2: C B = 0 and k_p = C A B
        assert (plant.C @ plant.B_u).item() == 0.0
        assert plant.k_p == pytest.approx((plant.C @ plant.A @ plant.B_u).item(), rel=1e-9)


def test_design_plant_structure_follows_the_study() -> None:
    design, truth = design_plant(STUDY), truth_plant(STUDY)
    assert design.n_states == 2 * STUDY.plant.design_modes
    assert truth.n_states == 2 * STUDY.plant.truth_modes
    np.testing.assert_allclose(design.B_d, design.B_u)
    assert design.damping_ratios == (0.01,)
    assert design.natural_frequencies_rad_s[0] == pytest.approx(
        truth.natural_frequencies_rad_s[0], rel=1e-12
    )
    assert design.output_label == "sensor_voltage" and design.sign_kp == 1
    assert plant_for(STUDY, "design") is design  # cached per study hash


def test_sensor_output_is_gamma_inverse_times_b_s_transpose_q() -> None:
    tip_study = with_overrides(STUDY, {"plant.output": "tip_displacement"})
    tip, volts = plant_for(tip_study, "truth"), truth_plant(STUDY)
    np.testing.assert_allclose(tip.C, tip.C_tip)
    np.testing.assert_allclose(volts.C_tip, tip.C_tip)
    # per mode, the sensor sees B_s^T phi / gamma_s: top actuator and bottom sensor collocated,
    # so each mode's actuator and sensor factors have opposite signs, and eq 10's minus makes
    # every modal residue c_i b_i positive; the tip of mode 1 moves against the voltage.
    b = volts.B_u.ravel()[1::2]
    c = volts.C.ravel()[0::2]
    assert np.all(c * b > 0)
    assert design_plant(STUDY).sign_kp == 1
    assert plant_for(tip_study, "design").sign_kp == -1


def test_plant_casadi_function_is_the_state_space_model() -> None:
    plant = truth_plant(STUDY)
    f = plant.to_casadi()
    x = np.linspace(-1, 1, plant.n_states)
    out = f(x=ca.DM(x), u=0.3, d=-0.1)
    np.testing.assert_allclose(
        np.array(out["xdot"]).ravel(), plant.A @ x + plant.B_u.ravel() * 0.2, rtol=1e-12
    )
    np.testing.assert_allclose(float(out["y"]), (plant.C @ x).item(), rtol=1e-12)


def test_unknown_plant_name_is_a_parameter_error() -> None:
    with pytest.raises(ParameterError, match="plant must be one of design, truth, got 'real'"):
        plant_for(STUDY, "real")
