"""The frozen-theta* loop simulated against W_m(s) r, and a wrong theta for contrast."""

from __future__ import annotations

import numpy as np

from workbench.control.matching import theta_star
from workbench.plant.model import modal_plant
from workbench.study.model import load_study
from workbench.verify.matched import matched_response


def test_theta_star_reproduces_reference_and_others_do_not() -> None:
    plant = modal_plant(
        name="design",
        omegas=np.array([10.3]),
        zetas=np.array([0.01]),
        b_modal=np.array([0.7]),
        c_modal=np.array([1.0]),
        c_tip_modal=np.array([1.0]),
        output_label="y",
    )
    mrac = load_study().mrac
    th = theta_star(plant, mrac)
    good = matched_response(plant, mrac, th, duration=5.0)
    assert good["rel_error"] <= 1e-7
    bad = matched_response(plant, mrac, th * np.array([1.0, 1.0, 1.01, 1.0]), duration=5.0)
    assert bad["rel_error"] >= 1e-4  # a 1 % error in theta3* shows 4 decades above tol
