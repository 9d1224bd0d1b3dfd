"""Signals: Simulink noise statistics, chirp frequency (against scipy), windows, scenario inputs."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal as sps

from workbench.errors import ParameterError
from workbench.plant.model import modal_plant
from workbench.sim.signals import (
    band_limited_white_noise,
    chirp_frequency_hz,
    linear_chirp,
    reference_signal,
    scenario_signals,
    windowed_sine,
)
from workbench.study.model import Reference, load_study, with_overrides

PLANT = modal_plant(
    name="design",
    omegas=np.array([9.0]),
    zetas=np.array([0.01]),
    b_modal=np.array([1.0]),
    c_modal=np.array([1.0]),
    c_tip_modal=np.array([1.0]),
    output_label="y",
)


def test_noise_variance_is_power_over_sample_time_and_held() -> None:
    ts, power = 0.01, 0.05
    t = np.arange(0, 400.0, 1e-3)  # 40000 samples of the noise, each held for 10 steps
    v = band_limited_white_noise(t, power=power, sample_time=ts, seed=7)
    samples = v[::10]
    # the sample variance of N normal draws has a relative std of sqrt(2/N) = 0.7 %: allow 4 %
    assert samples.var() == pytest.approx(power / ts, rel=0.04)
    assert abs(samples.mean()) < 4 * np.sqrt(power / ts / samples.size)
    held = v.reshape(-1, 10)
    assert np.all(held == held[:, :1])  # constant over each sample interval
    # consecutive draws uncorrelated (lag-1 autocorrelation within 4 standard errors)
    rho = np.corrcoef(samples[:-1], samples[1:])[0, 1]
    assert abs(rho) < 4 / np.sqrt(samples.size)


def test_noise_is_seeded_and_reproducible() -> None:
    t = np.arange(0, 1.0, 1e-3)
    a = band_limited_white_noise(t, power=0.05, sample_time=0.01, seed=3)
    b = band_limited_white_noise(t, power=0.05, sample_time=0.01, seed=3)
    c = band_limited_white_noise(t, power=0.05, sample_time=0.01, seed=4)
    expected = np.random.default_rng(3).standard_normal(100) * np.sqrt(0.05 / 0.01)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert np.allclose(a[::10], expected, rtol=0, atol=1e-15)


def test_chirp_matches_scipy_and_its_instantaneous_frequency() -> None:
    t = np.linspace(0, 40, 400001)[:-1]
    mine = linear_chirp(t, amplitude=1.0, f0_hz=0.1, f1_hz=4.0, start=0.0, stop=40.0)
    # scipy.signal.chirp is cos(phase); sin(phase) = cos(phase - 90 deg)
    ref = sps.chirp(t, f0=0.1, t1=40.0, f1=4.0, method="linear", phi=-90)
    assert np.max(np.abs(mine - ref)) < 1e-9
    # frequency from the spacing of upward zero crossings, against f0 + (f1 - f0) t / T
    up = np.flatnonzero((mine[:-1] < 0) & (mine[1:] >= 0))
    tc = t[up] - mine[up] * (t[up + 1] - t[up]) / (mine[up + 1] - mine[up])
    f_measured = 1 / np.diff(tc)
    f_expected = chirp_frequency_hz(
        0.5 * (tc[1:] + tc[:-1]), f0_hz=0.1, f1_hz=4.0, start=0, stop=40
    )
    assert np.max(np.abs(f_measured / f_expected - 1)) < 2e-3
    assert chirp_frequency_hz(np.array([0.0, 40.0]), f0_hz=0.1, f1_hz=4.0, start=0, stop=40) == (
        pytest.approx([0.1, 4.0])
    )


def test_windowed_sine_is_zero_outside_its_window() -> None:
    t = np.array([-1.0, 0.0, 0.25, 4.999, 5.0, 7.0])
    v = windowed_sine(t, amplitude=2.0, omega=2 * np.pi, start=0.0, stop=5.0)
    assert v == pytest.approx([0.0, 0.0, 2.0, 2 * np.sin(2 * np.pi * 4.999), 0.0, 0.0])


def test_reference_kinds() -> None:
    t = np.array([0.0, 0.125, 1.0])
    assert np.all(reference_signal(t, Reference()) == 0)
    assert reference_signal(t, Reference(kind="step", amplitude=0.3)) == pytest.approx([0.3] * 3)
    sine = reference_signal(t, Reference(kind="sine", amplitude=2.0, frequency_hz=2.0))
    assert sine == pytest.approx([0.0, 2.0, 0.0], abs=1e-12)


def test_scenario_signals_use_the_plants_natural_frequency_and_switch_on() -> None:
    study = load_study()
    d, r, on = scenario_signals(study, "fig2", PLANT)
    dt = study.simulation.dt
    tm = (np.arange(d.size) + 0.5) * dt
    assert d.size == 40000 and np.all(r == 0)
    assert d[:5000] == pytest.approx(np.sin(9.0 * tm[:5000]), abs=1e-12)
    assert np.all(d[5000:] == 0)
    assert np.all(on[:5000] == 0) and np.all(on[5000:] == 1)
    d3, _, _ = scenario_signals(study, "fig3", PLANT)
    noise = d3 - np.where(tm < 5.0, np.sin(9.0 * tm), 0.0)
    assert noise[::10].var() == pytest.approx(0.05 / 0.01, rel=0.1)
    assert not np.array_equal(scenario_signals(study, "fig3", PLANT, seed=11)[0], d3)


def test_bad_signal_input_is_a_parameter_error() -> None:
    with pytest.raises(ParameterError, match="noise.power"):
        band_limited_white_noise(np.array([0.0]), power=-1.0, sample_time=0.01, seed=0)
    with pytest.raises(ParameterError, match="seed must be an integer >= 0"):
        band_limited_white_noise(np.array([0.0]), power=1.0, sample_time=0.01, seed=-2)
    with pytest.raises(ParameterError, match="excitation.stop"):
        linear_chirp(np.array([0.0]), amplitude=1, f0_hz=1, f1_hz=2, start=1.0, stop=1.0)
    study = with_overrides(load_study(), {"scenarios.fig2.excitation.mode": 3})
    with pytest.raises(ParameterError, match="excitation.mode must be <= 1"):
        scenario_signals(study, "fig2", PLANT)
    with pytest.raises(ParameterError, match="scenario must be one of"):
        scenario_signals(study, "fig9", PLANT)
