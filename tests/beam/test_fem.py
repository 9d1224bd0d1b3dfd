"""FEM beam against independent results: analytic cantilever, convergence, exact special cases."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from workbench.beam import piezo
from workbench.beam.fem import BeamModel, dense_matrices, sparse_matrices
from workbench.beam.modal import modal_analysis
from workbench.errors import ParameterError
from workbench.study.model import load_study

STUDY = load_study()
#: beta_n L of a clamped-free Euler-Bernoulli beam (roots of cos x cosh x = -1).
BETA_L = np.array([1.8751040687, 4.6940911330, 7.8547574382])


def analytic_omegas(model: BeamModel, thickness: float | None = None) -> np.ndarray:
    P = model.parameters
    t = P["beam.thickness"] if thickness is None else thickness
    ei = P["beam.youngs_modulus"] * P["beam.width"] * t**3 / 12
    rho_a = P["beam.density"] * P["beam.width"] * t
    return BETA_L**2 / P["beam.length"] ** 2 * np.sqrt(ei / rho_a)


def bare(elements: int) -> BeamModel:
    return BeamModel.from_study(STUDY, elements=elements, with_patches=False)


def test_bare_beam_matches_analytic_cantilever_with_20_elements() -> None:
    model = bare(20)
    rel = modal_analysis(model, 3).omegas / analytic_omegas(model) - 1
    # discretisation error of 20 cubic elements: 5e-8, 2e-6, 2e-5 for modes 1-3
    assert np.all(np.abs(rel) < [1e-6, 1e-5, 3e-5]), rel


def test_frequency_error_converges_like_h_to_the_fourth() -> None:
    errors = []
    for n in (4, 8, 16):
        model = bare(n)
        errors.append(np.abs(modal_analysis(model, 3).omegas / analytic_omegas(model) - 1))
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    # halving h divides the error by 2^4 = 16 (asymptotically); allow 12..20
    assert np.all((ratios > 12) & (ratios < 20)), ratios


@pytest.mark.parametrize("mesh_kind", ["uniform", "conforming"])
def test_mass_and_stiffness_are_symmetric_positive_definite(mesh_kind: str) -> None:
    model = replace(BeamModel.from_study(STUDY, elements=7), mesh_kind=mesh_kind)
    fem = dense_matrices(model)
    for A in (fem.M, fem.K):
        np.testing.assert_allclose(A, A.T, rtol=0, atol=1e-14 * np.abs(A).max())
        assert np.linalg.eigvalsh(A).min() > 0


def test_sparse_assembly_equals_the_symbolic_one() -> None:
    model = BeamModel.from_study(STUDY, elements=9)
    d, s = dense_matrices(model), sparse_matrices(model)
    np.testing.assert_allclose(s.K.toarray(), d.K, rtol=1e-13, atol=1e-13 * np.abs(d.K).max())
    np.testing.assert_allclose(s.M.toarray(), d.M, rtol=1e-13, atol=1e-13 * np.abs(d.M).max())
    np.testing.assert_allclose(s.B_a, d.B_a, atol=1e-15)
    np.testing.assert_allclose(s.B_s, d.B_s, atol=1e-15)


@pytest.mark.parametrize("field", ["length", "width", "thickness"])
def test_a_patch_of_zero_size_changes_nothing(field: str) -> None:
    model = BeamModel.from_study(STUDY)
    for patch in ("actuator", "sensor"):
        model = model.with_value(f"beam.patches.{patch}.{field}", 0.0)
    with_zero, without = dense_matrices(model), dense_matrices(replace(model, with_patches=False))
    # equal up to round-off: the element is still integrated in pieces at the patch edges
    for a, b in ((with_zero.K, without.K), (with_zero.M, without.M)):
        np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-13 * np.abs(b).max())
    if field != "thickness":  # a wafer of zero thickness still has a lever arm T/2
        assert np.all(with_zero.B_a == 0)


def test_a_patch_of_beam_material_over_the_whole_beam_is_a_thicker_beam() -> None:
    model = BeamModel.from_study(STUDY, elements=20)
    P = model.parameters
    extra = 0.4e-3
    for field, value in (
        ("start", 0.0),
        ("length", P["beam.length"]),
        ("width", P["beam.width"]),
        ("thickness", extra),
        ("youngs_modulus", P["beam.youngs_modulus"]),
        ("density", P["beam.density"]),
    ):
        model = model.with_value(f"beam.patches.actuator.{field}", value)
    model = model.with_value("beam.patches.sensor.length", 0.0)
    thick = P["beam.thickness"] + extra
    w = modal_analysis(model, 3).omegas
    w_thick = modal_analysis(bare(20).with_value("beam.thickness", thick), 3).omegas
    np.testing.assert_allclose(w, w_thick, rtol=1e-10)
    np.testing.assert_allclose(w, analytic_omegas(model, thickness=thick), rtol=3e-5)


def test_patch_edges_between_nodes_converge_and_conforming_mesh_agrees() -> None:
    def f1(n: int, kind: str) -> float:
        m = replace(BeamModel.from_study(STUDY, elements=n), mesh_kind=kind)
        return float(modal_analysis(m, 1).omegas[0])

    reference = f1(96, "conforming")
    assert abs(f1(6, "conforming") / reference - 1) < 1e-4
    errors = [abs(f1(n, "uniform") / reference - 1) for n in (6, 24, 96)]
    assert errors[0] > errors[1] > errors[2]  # O(h) only: the element spans the stiffness jump


def test_coupling_of_a_patch_on_exactly_one_element_is_eq_6() -> None:
    model = BeamModel.from_study(STUDY)
    h = model.value("beam.length") / model.elements
    model = model.with_value("beam.patches.actuator.start", h).with_value(
        "beam.patches.actuator.length", h
    )
    b = dense_matrices(model).B_a
    c = piezo.moment_coefficient(model.parameters, "actuator", "top")
    expected = np.zeros(model.n_dof)
    expected[[1, 3]] = [c, -c]  # b2 = -b4 = -d31 Ep Wp (zeta + tp/2), slopes of nodes 1, 2
    np.testing.assert_allclose(b, expected, rtol=1e-12, atol=1e-12 * abs(c))
    assert c == pytest.approx(-1.8e-10 * 6.3e10 * 0.033274 * (0.5e-3 + 2.53e-3 / 2), rel=1e-12)


def test_capacitance_term_is_eq_5_with_h_the_patch_length() -> None:
    gamma = dense_matrices(BeamModel.from_study(STUDY)).gamma_s
    expected = 7e-3 * 0.014 / 2.53e-3 * (1.5e-8 - (1.8e-10) ** 2 * 6.3e10)
    assert gamma == pytest.approx(expected, rel=1e-12)


def test_patch_stiffness_uses_the_composite_neutral_axis() -> None:
    P = BeamModel.from_study(STUDY).parameters
    ei, rho_a = piezo.section(P, [("actuator", "top")])
    E, W, T = 7.03e10, 0.0531, 1e-3
    Ep, Wp, tp = 6.3e10, 0.033274, 2.53e-3
    zn = Ep * Wp * tp * (T / 2 + tp / 2) / (E * W * T + Ep * Wp * tp)
    expected = E * (W * T**3 / 12 + W * T * zn**2) + Ep * (
        Wp * tp**3 / 12 + Wp * tp * (T / 2 + tp / 2 - zn) ** 2
    )
    assert ei == pytest.approx(expected, rel=1e-12)
    assert rho_a == pytest.approx(2690 * W * T + 7500 * Wp * tp, rel=1e-12)


@pytest.mark.parametrize("elements", [0, -3, 2.5, True, "6"])
def test_bad_element_counts_are_parameter_errors(elements: object) -> None:
    with pytest.raises(ParameterError, match="elements must be an integer >= 1"):
        BeamModel.from_study(STUDY, elements=elements)  # type: ignore[arg-type]


def test_an_unknown_mesh_kind_is_a_parameter_error() -> None:
    with pytest.raises(ParameterError, match="beam.mesh must be one of uniform, conforming"):
        replace(BeamModel.from_study(STUDY), mesh_kind="adaptive")


def test_conforming_mesh_with_patches_converges_like_h_to_the_fourth() -> None:
    def omegas(n: int) -> np.ndarray:
        m = replace(BeamModel.from_study(STUDY, elements=n), mesh_kind="conforming")
        return modal_analysis(m, 3).omegas

    reference = omegas(96)
    errors = [np.abs(omegas(n) / reference - 1) for n in (6, 12, 24)]
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    # every element has a uniform section again: h^4, refining by 2 gains ~16 (at 24 elements
    # the first mode's error, 3e-9, already reaches the reference's own, hence only a floor)
    assert np.all(ratios > 10), ratios
    assert np.all((ratios[0] > 12) & (ratios[0] < 20)), ratios
