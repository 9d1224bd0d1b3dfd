"""Calibration against the closed-form least-squares scale of a uniform beam."""

from __future__ import annotations

import math

import numpy as np
import pytest

from workbench.beam.calibrate import calibrate, effective_study, single_parameter_fits
from workbench.beam.fem import BeamModel
from workbench.beam.modal import modal_analysis
from workbench.errors import ParameterError
from workbench.plant.from_study import design_plant
from workbench.study.model import load_study, with_overrides

STUDY = load_study()


def optimal_scale() -> float:
    """All bare frequencies scale together: min sum (s a_i/g_i - 1)^2 has s = sum q / sum q^2."""
    a = modal_analysis(BeamModel.from_study(STUDY, with_patches=False), 3).omegas
    q = a / np.array(STUDY.paper.table3.bare_rad_s)
    return float(q.sum() / (q**2).sum())


@pytest.mark.parametrize(
    ("parameter", "power"),
    [
        ("beam.thickness", 1.0),  # omega ~ T
        ("beam.youngs_modulus", 2.0),  # omega ~ sqrt(E)
        ("beam.length", -0.5),  # omega ~ 1/L^2
        ("beam.density", -2.0),  # omega ~ 1/sqrt(rho)
    ],
)
def test_single_parameter_fit_to_table3_bare_is_the_closed_form_scale(
    parameter: str, power: float
) -> None:
    fit = calibrate(
        STUDY, parameter=parameter, target="table3_bare", modes=3, method="least_squares"
    )
    assert fit.converged and fit.iterations <= 10 and fit.method == "least_squares"
    assert fit.ratio == pytest.approx(optimal_scale() ** power, rel=1e-7)
    # the default takes the closed form (one modal analysis) and must land on the same value
    closed = calibrate(STUDY, parameter=parameter, target="table3_bare", modes=3)
    assert closed.method == "closed_form" and closed.iterations == 0
    assert closed.fitted == pytest.approx(fit.fitted, rel=1e-8)
    np.testing.assert_allclose(closed.fitted_rad_s, fit.fitted_rad_s, rtol=1e-8)
    assert closed.residual_rms == pytest.approx(fit.residual_rms, rel=1e-6)
    # the bare frequencies of Tables I/II are ~20 % low; the fitted beam misses Table III's
    # mode ratios by 0.5 % rms (they are not those of a uniform 6-element cantilever)
    assert 0.004 < fit.residual_rms < 0.007


def test_measured_fundamental_is_met_exactly() -> None:
    fit = calibrate(STUDY, target="measured_fundamental")
    assert fit.modes == 1 and fit.converged
    assert fit.fitted_rad_s[0] == pytest.approx(2 * math.pi * 1.6, rel=1e-8)


def test_calibrated_study_uses_the_fitted_value_and_says_so() -> None:
    cal = with_overrides(
        STUDY,
        {"calibration.mode": "calibrated", "calibration.target": "measured_fundamental"},
    )
    used = effective_study(cal)
    fit = calibrate(cal)
    assert used.beam.thickness == fit.fitted != STUDY.beam.thickness
    w = design_plant(cal).natural_frequencies_rad_s[0]
    assert w == pytest.approx(2 * math.pi * 1.6, rel=1e-9)
    assert effective_study(STUDY) is STUDY


def test_a_parameter_that_cannot_move_the_target_is_a_parameter_error() -> None:
    with pytest.raises(ParameterError, match="calibration.parameter must change the target"):
        calibrate(STUDY, parameter="beam.patches.actuator.thickness", target="table3_bare")
    with pytest.raises(ParameterError, match="calibration.parameter must be one of"):
        calibrate(STUDY, parameter="beam.width")


def test_single_parameter_fits_cover_the_four_beam_parameters() -> None:
    fits = single_parameter_fits(STUDY)
    assert sorted(fits) == sorted(
        ["beam.thickness", "beam.youngs_modulus", "beam.length", "beam.density"]
    )


def test_an_unreachable_target_ends_unconverged_without_crashing() -> None:
    # thicker or thinner actuator wafers never lift the patched f1 to 1.6 Hz (it peaks ~1.41 Hz)
    fit = calibrate(
        STUDY, parameter="beam.patches.actuator.thickness", target="measured_fundamental"
    )
    assert fit.residual_rms > 0.1 and fit.fitted_rad_s[0] < 2 * math.pi * 1.45
