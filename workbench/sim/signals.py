"""Excitation, disturbance and reference signals of the scenarios (seeded, reproducible).

All functions take an array of times ``t`` (s) and return an array of the same shape.

* :func:`windowed_sine`: :math:`A \\sin(\\omega (t - t_0))` on :math:`t_0 \\le t < t_1`, else 0;
  the "natural-frequency excitation" uses :math:`\\omega` = the simulated plant's natural
  frequency of mode ``excitation.mode``.
* :func:`linear_chirp`:
  :math:`A \\sin\\big(2\\pi (f_0 \\tau + \\tfrac{f_1 - f_0}{2T}\\tau^2)\\big)`,
  :math:`\\tau = t - t_0`, :math:`T = t_1 - t_0`, so the instantaneous frequency is
  :math:`f_0 + (f_1 - f_0)\\tau/T` (0.1 -> 4 Hz over 40 s in Fig. 6).
* :func:`band_limited_white_noise`: Simulink's block of that name: at every sample time
  :math:`k T_s` a draw of :math:`\\mathcal N(0, P/T_s)` (noise power ``P``), held until the next
  sample; draws from ``numpy.random.default_rng(seed).standard_normal``.
* :func:`scenario_signals`: the disturbance ``d = excitation + noise`` and reference ``r`` of a
  scenario.

The simulator holds inputs constant over each integration step; it samples them at the step's
midpoint :math:`t_k + h/2` (:func:`step_times`), which keeps the zero-order hold second-order
accurate for the sines and lands inside the hold interval of the noise.
"""

from __future__ import annotations

import numpy as np

from workbench.errors import ParameterError
from workbench.plant.model import Plant
from workbench.study.model import Excitation, Noise, Reference, Study


def _window(t: np.ndarray, start: float, stop: float) -> np.ndarray:
    return ((t >= start) & (t < stop)).astype(float)


def windowed_sine(
    t: np.ndarray, *, amplitude: float, omega: float, start: float, stop: float
) -> np.ndarray:
    """:math:`A\\sin(\\omega(t - t_0))` for :math:`t_0 \\le t < t_1`, zero elsewhere."""
    t = np.asarray(t, float)
    return amplitude * np.sin(omega * (t - start)) * _window(t, start, stop)


def linear_chirp(
    t: np.ndarray, *, amplitude: float, f0_hz: float, f1_hz: float, start: float, stop: float
) -> np.ndarray:
    """Linear chirp from ``f0_hz`` at ``start`` to ``f1_hz`` at ``stop``, zero outside."""
    t = np.asarray(t, float)
    span = stop - start
    if span <= 0:
        raise ParameterError(f"excitation.stop must be > excitation.start = {start}, got {stop}")
    tau = t - start
    phase = 2.0 * np.pi * (f0_hz * tau + 0.5 * (f1_hz - f0_hz) / span * tau**2)
    return amplitude * np.sin(phase) * _window(t, start, stop)


def chirp_frequency_hz(
    t: np.ndarray, *, f0_hz: float, f1_hz: float, start: float, stop: float
) -> np.ndarray:
    """Instantaneous frequency of :func:`linear_chirp`, :math:`f_0 + (f_1 - f_0)(t - t_0)/T`."""
    return f0_hz + (f1_hz - f0_hz) * (np.asarray(t, float) - start) / (stop - start)


def band_limited_white_noise(
    t: np.ndarray, *, power: float, sample_time: float, seed: int
) -> np.ndarray:
    """Simulink band-limited white noise: held :math:`\\mathcal N(0, P/T_s)` samples.

    Parameters
    ----------
    t
        Times (s), ``>= 0``.
    power
        Noise power ``P`` (the height of the power spectral density).
    sample_time
        :math:`T_s`; the value is redrawn at every multiple of it.
    seed
        Seed of the ``numpy.random.Generator``; the k-th draw belongs to :math:`[kT_s, (k+1)T_s)`.
    """
    t = np.asarray(t, float)
    if not isinstance(seed, int | np.integer) or isinstance(seed, bool) or seed < 0:
        raise ParameterError(f"seed must be an integer >= 0, got {seed!r}")
    if power <= 0 or sample_time <= 0:
        raise ParameterError(
            f"noise.power and noise.sample_time must be > 0, got {power} and {sample_time}"
        )
    if t.size and t.min() < 0:
        raise ParameterError(f"noise times must be >= 0, got {t.min()}")
    index = np.floor(t / sample_time + 1e-9).astype(np.int64)
    count = int(index.max()) + 1 if t.size else 0
    draws = np.random.default_rng(seed).standard_normal(count) * np.sqrt(power / sample_time)
    return draws[index]


def excitation_signal(t: np.ndarray, ex: Excitation, plant: Plant) -> np.ndarray:
    """The scenario's excitation (enters with ``u``, eq 11) at times *t*."""
    if ex.kind == "none":
        return np.zeros_like(np.asarray(t, float))
    if ex.kind == "natural":
        freqs = plant.natural_frequencies_rad_s
        if ex.mode > len(freqs):
            raise ParameterError(
                f"excitation.mode must be <= {len(freqs)} (modes of the {plant.name} plant), "
                f"got {ex.mode}"
            )
        omega = freqs[ex.mode - 1]
        return windowed_sine(t, amplitude=ex.amplitude, omega=omega, start=ex.start, stop=ex.stop)
    if ex.kind == "sine":
        omega = 2 * np.pi * ex.frequency_hz
        return windowed_sine(t, amplitude=ex.amplitude, omega=omega, start=ex.start, stop=ex.stop)
    return linear_chirp(
        t, amplitude=ex.amplitude, f0_hz=ex.f0_hz, f1_hz=ex.f1_hz, start=ex.start, stop=ex.stop
    )


def reference_signal(t: np.ndarray, ref: Reference) -> np.ndarray:
    """``r(t)``: zero (suppression), a step of ``amplitude`` at t = 0, or a sine."""
    t = np.asarray(t, float)
    if ref.kind == "zero":
        return np.zeros_like(t)
    if ref.kind == "step":
        return np.full_like(t, ref.amplitude)
    return ref.amplitude * np.sin(2 * np.pi * ref.frequency_hz * t)


def noise_signal(t: np.ndarray, noise: Noise | None, *, seed: int | None = None) -> np.ndarray:
    """The scenario's noise (zero if it has none); *seed* overrides ``noise.seed``."""
    if noise is None:
        return np.zeros_like(np.asarray(t, float))
    return band_limited_white_noise(
        t,
        power=noise.power,
        sample_time=noise.sample_time,
        seed=noise.seed if seed is None else seed,
    )


def step_times(dt: float, n_steps: int) -> np.ndarray:
    """Midpoints :math:`t_k + h/2` at which the held inputs of each step are sampled."""
    return (np.arange(n_steps) + 0.5) * dt


def scenario_signals(
    study: Study, name: str, plant: Plant, *, seed: int | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Held inputs ``(d, r, on)`` of scenario *name*, one value per integration step.

    ``on[k] = 1`` when the step starts at or after ``control_on``.
    """
    sc = study.scenario(name)
    dt = study.simulation.dt
    n = int(round(sc.duration / dt))
    tm = step_times(dt, n)
    d = excitation_signal(tm, sc.excitation, plant) + noise_signal(tm, sc.noise, seed=seed)
    r = reference_signal(tm, sc.reference)
    on = (np.arange(n) * dt >= sc.control_on - 1e-9 * dt).astype(float)
    return d, r, on
