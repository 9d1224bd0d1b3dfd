"""Cross-field rules of a study that types and ranges alone cannot say.

Patches on the beam and not overlapping on one face, monic Hurwitz polynomials of the right
degree, parameter vectors of length 2n, step sizes that divide horizons, sweeps that name real
fields. Each broken rule is a one-line :class:`~workbench.errors.ParameterError` naming the field.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from workbench.errors import ParameterError, did_you_mean
from workbench.plant.user import plant_from_study_table
from workbench.runtime.limits import MAX_STEPS
from workbench.study.schema import Study
from workbench.study.sections.beam import Patch


def _is_monic_hurwitz(coeffs: tuple[float, ...]) -> tuple[bool, str]:
    if len(coeffs) == 0 or not all(math.isfinite(c) for c in coeffs):
        return False, "finite coefficients"
    if coeffs[0] != 1.0:
        return False, "monic (leading coefficient 1)"
    if len(coeffs) == 1:
        return True, ""
    roots = np.roots(coeffs)
    if np.any(roots.real >= 0):
        return False, "Hurwitz (all roots in the open left half-plane)"
    return True, ""


def _divides(whole: float, step: float) -> bool:
    """Whether *step* divides *whole* to 1e-9 relative; a ratio that overflows does not."""
    ratio = whole / step
    if not math.isfinite(ratio):
        return False
    return abs(ratio - round(ratio)) <= 1e-9 * max(1.0, ratio)


def _steps(field: str, whole: float, step_field: str, step: float) -> None:
    """Refuse a horizon that needs more than :data:`MAX_STEPS` steps of *step*."""
    if whole / step > MAX_STEPS:
        raise ParameterError(
            f"{field} / {step_field} must be at most {MAX_STEPS} steps, got "
            f"{whole:g} / {step:g} = {whole / step:.4g} (shorten {field} or enlarge {step_field})"
        )


def numeric_paths(study: Study) -> list[str]:
    """Every dotted path of a numeric (int or float) field, for did-you-mean and docs."""
    out: list[str] = []

    def walk(node: Any, prefix: str) -> None:
        if isinstance(node, dict):
            for key, value in node.items():
                walk(value, f"{prefix}.{key}" if prefix else key)
        elif isinstance(node, int | float) and not isinstance(node, bool):
            out.append(prefix)

    walk(study.model_dump(mode="python"), "")
    return out


def check_study(s: Study) -> None:
    """Raise a one-line ParameterError for the first cross-field rule *s* breaks."""
    b = s.beam
    for name in ("actuator", "sensor"):
        p: Patch = getattr(b.patches, name)
        field = f"beam.patches.{name}"
        if p.d31 == 0:
            what = "no control input" if name == "actuator" else "no measured output"
            raise ParameterError(
                f"{field}.d31 must be a non-zero number (with d31 = 0 the plant has {what}, "
                f"k_p = 0), got {p.d31}"
            )
        if p.start + p.length > b.length * (1 + 1e-12):
            raise ParameterError(
                f"{field} must lie on the beam (start + length <= beam.length = {b.length}), "
                f"got start + length = {p.start + p.length:.6g}"
            )
        if p.width > b.width * (1 + 1e-12):
            raise ParameterError(f"{field}.width must be <= beam.width = {b.width}, got {p.width}")
    a, q = b.patches.actuator, b.patches.sensor
    if a.face == q.face and a.length > 0 and q.length > 0:
        overlap = min(a.start + a.length, q.start + q.length) - max(a.start, q.start)
        if overlap > 0:
            raise ParameterError(
                "beam.patches.sensor must not overlap beam.patches.actuator on the same face "
                f"({a.face}), got an overlap of {overlap:.6g} m"
            )
    t3 = s.paper.table3
    for key in ("bare_rad_s", "bare_hz", "with_patches_rad_s", "with_patches_hz"):
        if len(getattr(t3, key)) != 3:
            raise ParameterError(
                f"paper.table3.{key} must have 3 entries, got {len(getattr(t3, key))}"
            )
    pl = s.plant
    if pl.design_modes > pl.truth_modes:
        raise ParameterError(
            f"plant.design_modes must be <= plant.truth_modes = {pl.truth_modes}, "
            f"got {pl.design_modes}"
        )
    if pl.truth_modes > 2 * b.elements:
        raise ParameterError(
            f"plant.truth_modes must be <= 2 * beam.elements = {2 * b.elements} "
            f"(the mesh has that many modes), got {pl.truth_modes}"
        )
    m = s.mrac
    n = 2 * pl.design_modes
    ok, need = _is_monic_hurwitz(m.lambda_den)
    if not ok:
        raise ParameterError(f"mrac.lambda_den must be {need}, got {list(m.lambda_den)}")
    if len(m.lambda_den) != n:
        raise ParameterError(
            f"mrac.lambda_den must have degree n - 1 = {n - 1} (n = {n}, the design plant's "
            f"order), got degree {len(m.lambda_den) - 1}"
        )
    ok, need = _is_monic_hurwitz(m.reference_den)
    if not ok:
        raise ParameterError(f"mrac.reference_den must be {need}, got {list(m.reference_den)}")
    rel_deg = len(m.reference_den) - len(m.reference_num)
    if len(m.reference_num) == 0 or m.reference_num[0] == 0:
        raise ParameterError(
            "mrac.reference_num must have a non-zero leading coefficient, "
            f"got {list(m.reference_num)}"
        )
    if rel_deg != 2:
        raise ParameterError(
            "mrac.reference_num/reference_den must have relative degree 2 (the plant's, n* = 2), "
            f"got {rel_deg}"
        )
    if len(m.theta0) != 2 * n:
        raise ParameterError(f"mrac.theta0 must have 2n = {2 * n} entries, got {len(m.theta0)}")
    if len(m.gamma) != 2 * n or any(g <= 0 for g in m.gamma):
        raise ParameterError(
            f"mrac.gamma must have 2n = {2 * n} positive entries, got {list(m.gamma)}"
        )
    sim = s.simulation
    if sim.output_dt < sim.dt:
        raise ParameterError(
            f"simulation.output_dt must be >= simulation.dt = {sim.dt}, got {sim.output_dt}"
        )
    if not _divides(sim.output_dt, sim.dt):
        raise ParameterError(
            f"simulation.output_dt must be a multiple of simulation.dt = {sim.dt}, "
            f"got {sim.output_dt}"
        )
    for name, sc in s.scenarios.items():
        field = f"scenarios.{name}"
        _steps(f"{field}.duration", sc.duration, "simulation.dt", sim.dt)
        if not _divides(sc.duration, sim.output_dt):
            raise ParameterError(
                f"{field}.duration must be a multiple of simulation.output_dt = {sim.output_dt}, "
                f"got {sc.duration}"
            )
        if sc.control_on > sc.duration:
            raise ParameterError(
                f"{field}.control_on must be <= {field}.duration = {sc.duration}, "
                f"got {sc.control_on}"
            )
        ex = sc.excitation
        if ex.kind != "none" and ex.stop < ex.start:
            raise ParameterError(
                f"{field}.excitation.stop must be >= excitation.start = {ex.start}, got {ex.stop}"
            )
        if ex.kind == "natural" and ex.mode > pl.truth_modes:
            raise ParameterError(
                f"{field}.excitation.mode must be <= plant.truth_modes = {pl.truth_modes}, "
                f"got {ex.mode}"
            )
        if sc.noise is not None:
            if not _divides(sc.duration, sc.noise.sample_time):
                raise ParameterError(
                    f"{field}.noise.sample_time must divide {field}.duration = {sc.duration}, "
                    f"got {sc.noise.sample_time}"
                )
            if not _divides(sc.noise.sample_time, sim.dt):
                raise ParameterError(
                    f"{field}.noise.sample_time must be a multiple of simulation.dt = {sim.dt}, "
                    f"got {sc.noise.sample_time}"
                )
    w = s.worstcase
    _steps("worstcase.horizon", w.horizon, "simulation.dt", sim.dt)
    if w.grid == "auto":  # resolved per loop (workbench.worstcase.grid), a divisor of dt
        if not _divides(w.horizon, sim.dt):
            raise ParameterError(
                f"worstcase.horizon must be a multiple of simulation.dt = {sim.dt} "
                f"(worstcase.grid = 'auto'), got {w.horizon}"
            )
    elif w.horizon < w.grid:
        raise ParameterError(
            f"worstcase.horizon must be >= worstcase.grid = {w.grid} (one grid step), "
            f"got {w.horizon}"
        )
    elif not _divides(w.horizon, w.grid):
        raise ParameterError(
            f"worstcase.grid must divide worstcase.horizon = {w.horizon}, got {w.grid}"
        )
    else:
        _steps("worstcase.horizon", w.horizon, "worstcase.grid", w.grid)
    if w.window_start >= w.horizon:
        raise ParameterError(
            f"worstcase.window_start must be < worstcase.horizon = {w.horizon}, "
            f"got {w.window_start}"
        )
    for i, sw in enumerate(s.sweeps):
        if sw.scenario not in s.scenarios:
            raise ParameterError(
                f"sweeps[{i}].scenario must be one of {sorted(s.scenarios)}, got {sw.scenario!r}"
                + did_you_mean(sw.scenario, list(s.scenarios))
            )
        if sw.param not in numeric_paths(s):
            raise ParameterError(
                f"sweeps[{i}].param must be a numeric field path of the study, got {sw.param!r}"
                + did_you_mean(sw.param, numeric_paths(s))
            )
    for which in ("design", "truth"):
        plant_from_study_table(pl, m, which)  # user matrices: shapes, stability, k_p, n*
