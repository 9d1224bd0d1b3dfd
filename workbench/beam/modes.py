"""Natural frequencies with and without patches, beside Table III (``workbench modes``).

The JSON document holds DESIGN.md's keys (``elements``, ``bare``, ``with_patches``, ``paper``)
and, beyond them, the relative errors against Table III, the design and truth plants' numbers,
the mesh convergence study of the truth plant (``truth_mesh``), the calibration report (which
single parameter value would reproduce Table III) and Table III's own inconsistency.
``parameters`` says whether the study's values were used ``as_given`` or ``calibrated``.

The calibration report asks a question about the physical beam, so it is fitted on the
converged mesh of the truth plant, whatever ``--elements`` says: the discretisation error of a
coarse mesh would otherwise be absorbed into the fitted parameter (the paper's six elements put
the patched fundamental 11 % high), and a fine ``--elements`` mesh would be refitted for nothing.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np

from workbench.beam.calibrate import calibrate, effective_study, single_parameter_fits
from workbench.beam.fem import BeamModel
from workbench.beam.modal import deflection, modal_analysis
from workbench.errors import ParameterError
from workbench.plant.from_study import converged_mesh, plant_for
from workbench.results.record import Result
from workbench.study.model import Study, load_study, with_overrides

MODES = 3
#: Uniform element count of the converged reference mesh (conforming: nodes at patch edges).
REFERENCE_ELEMENTS = 48

MODEL_CHOICES = {
    "elements": "Euler-Bernoulli, Hermite cubic, clamped at x = 0, 4-point Gauss quadrature",
    "section": "bonded wafers: layered composite, EI about the composite neutral axis",
    "coupling": "eq 6 over the patch span: B^T q = c (w'(x_start) - w'(x_end)), "
    "c = -sign(face) d31 Ep Wp (T/2 + tp/2)",
    "gamma": "eq 5 with h = patch length: gamma = Wp Lp (eps3 - d31^2 Ep) / tp",
    "input": "u = actuator voltage, M q'' + K q = -B_a u (eq 10); d enters with u",
    "targets": "Table III's rad/s column (its bare mode 2 in Hz disagrees with it)",
}


def _relative(values: np.ndarray, reference: tuple[float, ...]) -> list[float]:
    ref = np.asarray(reference[: len(values)], float)
    return list((np.asarray(values) - ref) / ref)


def table3_inconsistencies(study: Study, rtol: float = 1e-3) -> list[dict[str, Any]]:
    """Rows of Table III whose rad/s and Hz columns disagree by more than *rtol*."""
    t3 = study.paper.table3
    out = []
    for column, rad, hz in (
        ("bare", t3.bare_rad_s, t3.bare_hz),
        ("with_patches", t3.with_patches_rad_s, t3.with_patches_hz),
    ):
        for i, (w, f) in enumerate(zip(rad, hz, strict=True)):
            implied = w / (2 * math.pi)
            if abs(implied - f) > rtol * f:
                out.append(
                    {
                        "column": column,
                        "mode": i + 1,
                        "printed_rad_s": w,
                        "printed_hz": f,
                        "rad_s_as_hz": implied,
                        "relative_difference": (f - implied) / implied,
                    }
                )
    return out


def natural_frequencies(*, study: Study | None = None, elements: int | None = None) -> Result:
    """Natural frequencies of *study* (optionally on another mesh) beside Table III.

    Parameters
    ----------
    study
        The study (default ``studies/paper.toml``).
    elements
        Element count replacing ``beam.elements`` (also for the plants).
    """
    study = load_study() if study is None else study
    if elements is not None:
        if isinstance(elements, bool) or not isinstance(elements, int) or 2 * elements < MODES:
            raise ParameterError(
                f"--elements must be an integer >= 2 (the first {MODES} modes need "
                f"2 x elements >= {MODES} degrees of freedom), got {elements!r}"
            )
        study = with_overrides(study, {"beam.elements": elements})
    if 2 * study.beam.elements < MODES:
        raise ParameterError(
            f"beam.elements must be >= 2 for the first {MODES} modes, got {study.beam.elements}"
        )
    used = effective_study(study)
    bare = modal_analysis(BeamModel.from_study(used, with_patches=False), MODES)
    patched = modal_analysis(BeamModel.from_study(used, with_patches=True), MODES)
    t3 = study.paper.table3
    convergence = converged_mesh(study)
    converged = with_overrides(
        study, {"beam.elements": convergence.uniform_elements, "beam.mesh": "conforming"}
    )
    fits = single_parameter_fits(converged)
    cal: dict[str, Any] = {
        "mode": study.calibration.mode,
        "report_mesh": {
            "mesh": "conforming",
            "uniform_elements": convergence.uniform_elements,
            "elements": convergence.final.elements,
        },
        "single_parameter_fits_table3_bare": {k: f.to_dict() for k, f in fits.items()},
        "measured_fundamental": calibrate(
            converged, target="measured_fundamental", modes=1
        ).to_dict(),
    }
    if study.calibration.mode == "calibrated":
        cal["fit"] = calibrate(study).to_dict()
    reference = {}
    for key, with_p in (("bare", False), ("with_patches", True)):
        ref_model = replace(
            BeamModel.from_study(used, elements=REFERENCE_ELEMENTS, with_patches=with_p),
            mesh_kind="conforming",
        )
        ref = modal_analysis(ref_model, MODES)
        reference[key] = {"hz": list(ref.hz), "rad_s": list(ref.omegas)}
    x, w_bare = deflection(bare.model, bare.shapes)
    _, w_patched = deflection(patched.model, patched.shapes)
    patches = used.beam.patches
    data = {
        "elements": study.beam.elements,
        "parameters": study.calibration.mode,
        "bare": {"hz": list(bare.hz), "rad_s": list(bare.omegas)},
        "with_patches": {"hz": list(patched.hz), "rad_s": list(patched.omegas)},
        "paper": {
            "bare_hz": list(t3.bare_hz),
            "with_patches_hz": list(t3.with_patches_hz),
            "bare_rad_s": list(t3.bare_rad_s),
            "with_patches_rad_s": list(t3.with_patches_rad_s),
            "measured_fundamental_hz": t3.measured_fundamental_hz,
        },
        "relative_error": {
            "bare_vs_rad_s": _relative(bare.omegas, t3.bare_rad_s),
            "with_patches_vs_rad_s": _relative(patched.omegas, t3.with_patches_rad_s),
            "bare_vs_hz": _relative(bare.hz, t3.bare_hz),
            "with_patches_vs_hz": _relative(patched.hz, t3.with_patches_hz),
        },
        "mesh_reference": {
            "mesh": "conforming",
            "elements": REFERENCE_ELEMENTS,
            **reference,
            "discretisation_error": {
                "bare": _relative(bare.omegas, tuple(reference["bare"]["rad_s"])),
                "with_patches": _relative(
                    patched.omegas, tuple(reference["with_patches"]["rad_s"])
                ),
            },
        },
        "plants": {w: plant_for(study, w).summary() for w in ("design", "truth")},
        "truth_mesh": {
            "truth_plant": "matrices" if study.plant.truth is not None else study.plant.truth_mesh,
            **convergence.to_dict(),
        },
        "calibration": cal,
        "table3_inconsistencies": table3_inconsistencies(study),
        "patches": {
            name: {"start": p.start, "length": p.length, "face": p.face}
            for name, p in (("actuator", patches.actuator), ("sensor", patches.sensor))
        },
        "model": MODEL_CHOICES,
    }
    arrays = {
        "x": x,
        "bare_shapes": w_bare,
        "with_patches_shapes": w_patched,
        "bare_rad_s": bare.omegas,
        "with_patches_rad_s": patched.omegas,
    }
    return Result.create("modes", data, study_name=study.name, study_hash=study.hash, arrays=arrays)
