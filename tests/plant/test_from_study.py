"""The study's plants: beam-built design and converged truth, and the user's own plants."""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import control
import numpy as np
import pytest

from workbench.beam.convergence import converge_mesh
from workbench.beam.fem import BeamModel
from workbench.commands.cli import main
from workbench.errors import ParameterError
from workbench.plant.from_study import (
    design_plant,
    plant_for,
    truth_convergence,
    truth_plant,
    with_plant,
)
from workbench.plant.model import Plant
from workbench.plant.user import check_usable
from workbench.sim.simulate import simulate_scenario
from workbench.study.model import load_study, with_overrides
from workbench.verify.claims import prove

STUDY = load_study()
PAPER = Path(__file__).resolve().parents[2] / "studies" / "paper.toml"
#: The claims DESIGN.md names, and the sign of rho (the other claims cost time for no more cover).
CONTRACT_CLAIMS = (
    "matching",
    "error_model",
    "kyp_as_printed",
    "kyp_rel_deg_2",
    "spr",
    "lyapunov_decrease",
    "sign_rho",
)


# ---------------------------------------------------------------- plants from the beam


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


def test_design_plant_stays_on_the_study_mesh_and_truth_on_the_converged_one() -> None:
    design, truth = design_plant(STUDY), truth_plant(STUDY)
    assert design.n_states == 2 * STUDY.plant.design_modes
    assert truth.n_states == 2 * STUDY.plant.truth_modes
    np.testing.assert_allclose(design.B_d, design.B_u)
    assert design.damping_ratios == (0.01,)
    assert design.output_label == "sensor_voltage" and design.sign_kp == 1
    assert plant_for(STUDY, "design") is design  # cached per study hash
    conv = truth_convergence(STUDY)
    assert conv is not None and conv.converged
    np.testing.assert_allclose(truth.natural_frequencies_rad_s, conv.final.rad_s, rtol=1e-12)
    # the paper's six uniform elements put the patched fundamental 11 % above the converged one
    assert design.natural_frequencies_rad_s[0] / truth.natural_frequencies_rad_s[0] == (
        pytest.approx(1.1116, abs=1e-3)
    )
    # plant.truth_mesh = "study" keeps the old truth plant: the design's mesh, more modes
    old = plant_for(with_overrides(STUDY, {"plant.truth_mesh": "study"}), "truth")
    assert old.natural_frequencies_rad_s[0] == pytest.approx(
        design.natural_frequencies_rad_s[0], rel=1e-12
    )


def test_converged_truth_plant_agrees_with_a_much_finer_mesh() -> None:
    # frequencies and the modal residues c_i b_i (hence k_p and the DC gain) of the truth plant
    truth = truth_plant(STUDY)
    tight = with_overrides(STUDY, {"plant.truth_tolerance": 1e-6})
    ref = truth_plant(tight)
    assert truth_convergence(tight).uniform_elements > truth_convergence(STUDY).uniform_elements
    np.testing.assert_allclose(
        truth.natural_frequencies_rad_s, ref.natural_frequencies_rad_s, rtol=1e-3
    )
    assert truth.k_p == pytest.approx(ref.k_p, rel=1e-3)
    assert truth.dc_gain == pytest.approx(ref.dc_gain, rel=1e-3)


def test_the_convergence_study_is_shared_by_studies_with_the_same_beam() -> None:
    other = with_overrides(STUDY, {"smc.eta": 3.0, "beam.elements": 20})
    assert truth_convergence(other) is truth_convergence(STUDY)
    assert truth_convergence(other) is converge_mesh(BeamModel.from_study(STUDY))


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


# ---------------------------------------------------------------- the user's own plants


def test_statespace_round_trip_keeps_matrices_and_frequency_response() -> None:
    for plant in (design_plant(STUDY), truth_plant(STUDY)):
        ss = plant.to_statespace()
        back = Plant.from_statespace(ss, name=plant.name)
        for key in ("A", "B_u", "B_d", "C", "D", "C_tip"):
            assert np.array_equal(getattr(back, key), getattr(plant, key)), key
        assert back.state_labels == plant.state_labels
        assert back.output_label == plant.output_label
        np.testing.assert_allclose(
            back.natural_frequencies_rad_s, plant.natural_frequencies_rad_s, rtol=1e-12
        )
        np.testing.assert_allclose(back.damping_ratios, plant.damping_ratios, rtol=1e-9)
        w = np.logspace(0, 3, 40)
        np.testing.assert_array_equal(
            back.to_statespace().frequency_response(w).complex, ss.frequency_response(w).complex
        )


def test_transfer_function_plant_has_its_gain_poles_and_relative_degree() -> None:
    # G(s) = 0.6 / (s^2 + 0.16 s + 64): omega = 8, zeta = 0.01, k_p = 0.6
    plant = Plant.from_transfer_function(control.tf([0.6], [1, 0.16, 64]))
    assert plant.k_p == pytest.approx(0.6, rel=1e-12)
    assert plant.transfer_function.relative_degree == 2
    assert plant.natural_frequencies_rad_s == pytest.approx((8.0,), rel=1e-12)
    assert plant.damping_ratios == pytest.approx((0.01,), rel=1e-9)
    s = 3.0 + 5.0j
    assert plant.transfer_function(s) == pytest.approx(0.6 / (s**2 + 0.16 * s + 64), rel=1e-12)
    np.testing.assert_array_equal(plant.B_d, plant.B_u)
    np.testing.assert_array_equal(plant.C_tip, plant.C)


def _study_file(tmp_path: Path, table: str) -> Path:
    path = tmp_path / "own.toml"
    path.write_text(PAPER.read_text() + "\n" + table)
    return path


def test_a_study_file_with_matrices_replaces_the_beam_plant(tmp_path: Path) -> None:
    study = load_study(
        _study_file(
            tmp_path,
            "[plant.design]\nA = [[0.0, 1.0], [-64.0, -0.16]]\nB = [0.0, 2.0]\nC = [0.3, 0.0]\n",
        )
    )
    plant = design_plant(study)
    assert plant.k_p == pytest.approx(0.6) and plant.n_states == 2
    assert plant.natural_frequencies_rad_s == pytest.approx((8.0,))
    assert truth_plant(study).n_states == 6  # the truth plant is still the converged beam


@pytest.mark.parametrize(
    ("table", "message"),
    [
        (
            "A = [[0.0, 1.0], [-64.0, -0.16]]\nB = [0.0, 2.0, 1.0]\nC = [0.3, 0.0]",
            "plant.design.B must have n = 2 entries (A is 2x2), got shape (3,)",
        ),
        (
            "A = [[0.0, 1.0, 0.0], [-64.0, -0.16, 0.0]]\nB = [0.0, 2.0]\nC = [0.3, 0.0]",
            "plant.design.A must be a square n x n matrix, got shape (2, 3)",
        ),
        (
            "A = [[0.0, 1.0], [-64.0, 0.16]]\nB = [0.0, 2.0]\nC = [0.3, 0.0]",
            "plant.design.A must be Hurwitz",
        ),
        (
            "A = [[0.0, 1.0], [-64.0, -0.16]]\nB = [0.0, 2.0]\nC = [0.0, 0.0]",
            "plant.design must have a non-zero transfer function (k_p != 0)",
        ),
        (
            "A = [[0.0, 1.0], [-64.0, -0.16]]\nB = [0.0, 2.0]\nC = [0.3, 0.1]",
            "plant.design must have relative degree 2",
        ),
        (
            "A = [[-1.0, 0.0, 0.0], [0.0, -2.0, 0.0], [0.0, 0.0, -3.0]]\n"
            "B = [1.0, 1.0, 1.0]\nC = [1.0, 1.0, 1.0]",
            "plant.design.A must be 2x2 (n = 2 x plant.design_modes",
        ),
        ("A = [[0.0, 1.0], [-64.0, -0.16]]\nB = [0.0, 2.0]", "plant.design.C is required"),
    ],
)
def test_unusable_matrices_are_one_line_errors_at_load(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, table: str, message: str
) -> None:
    path = _study_file(tmp_path, "[plant.design]\n" + table + "\n")
    with pytest.raises(ParameterError, match="^" + message.replace("(", r"\(").replace(")", r"\)")):
        load_study(path)
    assert main(["modes", str(path), "--json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    (line,) = captured.err.strip().splitlines()
    assert message in line


def test_an_unstable_truth_plant_is_refused_but_any_order_is_allowed() -> None:
    stable = control.tf([1.0, 2.0], [1.0, 3.0, 7.0, 5.0])  # relative degree 2, order 3
    assert truth_plant(with_plant(STUDY, "truth", stable)).n_states == 3
    with pytest.raises(ParameterError, match="plant.truth.A must be Hurwitz"):
        with_plant(STUDY, "truth", control.tf([1.0], [1.0, -1.0, 4.0]))
    with pytest.raises(ParameterError, match="system must be strictly proper"):
        with_plant(STUDY, "truth", control.tf([1.0, 0.0], [1.0, 1.0]))


def test_a_non_minimum_phase_design_model_is_refused() -> None:
    # (s - 1) / ((s + 1)(s + 2)(s + 3)): stable, relative degree 2, a zero at s = 1
    plant = Plant.from_transfer_function(control.tf([1.0, -1.0], [1.0, 6.0, 11.0, 6.0]))
    check_usable(plant, field="plant.design", relative_degree=2)  # fine as a truth model
    with pytest.raises(ParameterError, match=r"plant.design must be minimum phase .* 1\+0j"):
        check_usable(plant, field="plant.design", relative_degree=2, minimum_phase=True)


def test_user_copies_of_the_design_plant_give_the_same_simulation_and_proofs() -> None:
    short = with_overrides(STUDY, {"scenarios.fig4.duration": 8.0, "simulation.jit": False})
    own = with_plant(short, "design", design_plant(short).to_statespace())
    assert own.hash != short.hash and own.plant.design is not None
    for key in ("A", "B_u", "B_d", "C", "C_tip"):
        assert np.array_equal(getattr(design_plant(own), key), getattr(design_plant(short), key))
    for controller in ("mrac", "mrac_smc"):
        a = simulate_scenario(short, "fig4", controller)
        b = simulate_scenario(own, "fig4", controller)
        np.testing.assert_allclose(b.y, a.y, rtol=0, atol=1e-12 * np.abs(a.y).max())
        np.testing.assert_allclose(b.x, a.x, rtol=1e-9, atol=1e-12)
    only = tuple(f"workbench.proofs.{name}" for name in (*CONTRACT_CLAIMS, "common_p"))
    beam, user = prove(short, only=only), prove(own, only=only)
    assert [c.id for c in user] == [c.id for c in beam]
    for c_beam, c_user in zip(beam, user, strict=True):
        assert c_user.verdict == c_beam.verdict, c_beam.id
        assert c_user.margin == pytest.approx(c_beam.margin, rel=1e-6, abs=1e-9), c_beam.id
    # the same transfer function in controllable canonical form: margins are measured in the
    # realisation's coordinates, the verdicts are not (nor may the claims assume modal form)
    tf = design_plant(short).transfer_function
    g = control.tf(list(tf.num), list(tf.den))
    canonical = with_plant(short, "design", g)
    assert not np.allclose(design_plant(canonical).A, design_plant(short).A)
    assert [c.verdict for c in prove(canonical, only=only)] == [c.verdict for c in beam]
