"""The Plant object: transfer function against python-control, modal structure, conversions."""

from __future__ import annotations

import control
import numpy as np
import pytest

from workbench.plant.model import modal_plant, statespace_to_tf


def two_mode_plant():
    return modal_plant(
        name="design",
        omegas=np.array([8.0, 45.0]),
        zetas=np.array([0.01, 0.02]),
        b_modal=np.array([-0.3, 0.7]),
        c_modal=np.array([-2.0, -1.5]),
        c_tip_modal=np.array([0.1, 0.05]),
        output_label="sensor_voltage",
    )


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_statespace_to_tf_matches_python_control(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = 4
    A = rng.normal(size=(n, n)) - 3 * np.eye(n)
    B, C = rng.normal(size=(n, 1)), rng.normal(size=(1, n))
    D = np.array([[0.5 * seed]])
    tf = statespace_to_tf(A, B, C, D)
    g = control.ss2tf(A, B, C, D)
    num, den = np.asarray(g.num[0][0], float), np.asarray(g.den[0][0], float)
    np.testing.assert_allclose(tf.den, den / den[0], rtol=1e-9, atol=1e-12)
    num = num / den[0]
    np.testing.assert_allclose(tf.num, num[len(num) - len(tf.num) :], rtol=1e-8, atol=1e-10)
    s = 0.3 + 2.0j
    assert tf(s) == pytest.approx(np.polyval(num, s) / np.polyval(den / den[0], s), rel=1e-9)


def test_modal_plant_is_a_sum_of_damped_modes() -> None:
    p = two_mode_plant()
    assert p.state_labels == ("eta_1", "eta_1_dot", "eta_2", "eta_2_dot")
    assert p.n_states == 4
    s = 1.7j
    expected = sum(
        c * b / (s**2 + 2 * z * w * s + w**2)
        for w, z, b, c in zip([8.0, 45.0], [0.01, 0.02], [-0.3, 0.7], [-2.0, -1.5], strict=True)
    )
    assert p.transfer_function(s) == pytest.approx(expected, rel=1e-10)
    assert p.k_p == pytest.approx(0.6 - 1.05, rel=1e-12)  # sum c_i b_i, relative degree 2
    assert p.sign_kp == -1 and p.transfer_function.relative_degree == 2
    np.testing.assert_allclose(sorted(np.abs(p.poles)), [8.0, 8.0, 45.0, 45.0], rtol=1e-12)
    assert p.dc_gain == pytest.approx(0.6 / 64 - 1.05 / 2025, rel=1e-10)


def test_to_statespace_has_named_signals_and_the_same_gain() -> None:
    p = two_mode_plant()
    ss = p.to_statespace()
    assert ss.input_labels == ["u", "d"]
    assert ss.output_labels == ["sensor_voltage", "tip"]
    resp = ss(1.7j)
    assert resp[0, 0] == pytest.approx(p.transfer_function(1.7j), rel=1e-10)
    assert resp[0, 1] == pytest.approx(resp[0, 0], rel=1e-12)  # d enters with u


def test_summary_is_plain_data() -> None:
    summary = two_mode_plant().summary()
    assert summary["relative_degree"] == 2 and summary["sign_kp"] == -1
    assert len(summary["poles"]) == 4 and all(len(p) == 2 for p in summary["poles"])
    assert summary["damping_ratios"] == [0.01, 0.02]
