"""The report's Table III section: paper vs computed vs calibrated, the fits, the mode shapes,
the plants and the mesh convergence study behind the truth plant."""

from __future__ import annotations

from typing import Any

from workbench.report import figures
from workbench.report.fmt import get, num, pct, rel_error
from workbench.report.saved import SavedRun, SavedStep

COLUMNS = (
    ("bare", "Without actuators and sensors"),
    ("with_patches", "With actuators and sensors"),
)


def _values(step: SavedStep | None, column: str, unit: str) -> list[Any]:
    return list(get(step.data, f"{column}.{unit}", []) or []) if step is not None else []


def _table(given: SavedStep, calibrated: SavedStep | None, column: str) -> list[dict[str, Any]]:
    paper_rad = list(get(given.data, f"paper.{column}_rad_s", []) or [])
    paper_hz = list(get(given.data, f"paper.{column}_hz", []) or [])
    rad, hz = _values(given, column, "rad_s"), _values(given, column, "hz")
    cal_rad, cal_hz = _values(calibrated, column, "rad_s"), _values(calibrated, column, "hz")
    rows = []
    for i in range(max(len(paper_rad), len(rad))):
        p_rad = paper_rad[i] if i < len(paper_rad) else None
        c_rad = cal_rad[i] if i < len(cal_rad) else None
        rows.append(
            {
                "mode": i + 1,
                "paper_rad_s": num(p_rad),
                "paper_hz": num(paper_hz[i] if i < len(paper_hz) else None),
                "rad_s": num(rad[i] if i < len(rad) else None),
                "hz": num(hz[i] if i < len(hz) else None),
                "error": pct(rel_error(rad[i] if i < len(rad) else None, p_rad)),
                "cal_rad_s": num(c_rad),
                "cal_hz": num(cal_hz[i] if i < len(cal_hz) else None),
                "cal_error": pct(rel_error(c_rad, p_rad)),
            }
        )
    return rows


def _fit_text(fit: dict[str, Any]) -> str:
    return (
        f"{fit.get('parameter')}: {num(fit.get('initial'))} \u2192 {num(fit.get('fitted'))} "
        f"(\u00d7{num(fit.get('ratio'), 4)}), rms residual {pct(fit.get('residual_rms'))}, "
        + (
            "closed form"
            if fit.get("method") == "closed_form"
            else f"{fit.get('iterations')} iterations"
        )
        + ("" if fit.get("converged", True) else ", not converged")
    )


def _plants(data: dict[str, Any]) -> list[dict[str, Any]]:
    rows = []
    for name, p in (data.get("plants") or {}).items():
        rows.append(
            {
                "name": name,
                "modes": len(p.get("natural_frequencies_rad_s") or []),
                "output": p.get("output", ""),
                "k_p": num(p.get("k_p")),
                "sign_kp": num(p.get("sign_kp")),
                "relative_degree": num(p.get("relative_degree")),
                "dc_gain": num(p.get("dc_gain")),
                "frequencies": num(p.get("natural_frequencies_rad_s"), 4),
                "damping": num(p.get("damping_ratios"), 3),
            }
        )
    return rows


TRUTH_MESH = {
    "converged": "the truth plant is built on the last (converged) mesh",
    "study": "plant.truth_mesh = 'study': the truth plant stays on the study's mesh",
    "matrices": "the truth plant comes from the study's [plant.truth] matrices",
}


def convergence(data: dict[str, Any]) -> dict[str, Any] | None:
    """The mesh convergence table of the truth plant (None when the result has none).

    One row per conforming mesh: elements (nodes at the patch edges included), the first
    frequencies and their relative change from the previous mesh.
    """
    conv = data.get("truth_mesh")
    if not isinstance(conv, dict) or not conv.get("levels"):
        return None
    rows = []
    for level in conv["levels"]:
        change = level.get("change") or []
        rows.append(
            {
                "elements": num(level.get("elements")),
                "uniform": num(level.get("uniform_elements")),
                "hz": [num(v, 6) for v in level.get("hz") or []],
                "change": [f"{c:.1e}" for c in change] if change else [],
            }
        )
    return {
        "modes": conv.get("modes"),
        "tolerance": pct(conv.get("tolerance")).lstrip("+"),
        "converged": bool(conv.get("converged")),
        "use": TRUTH_MESH.get(str(conv.get("truth_plant")), str(conv.get("truth_plant"))),
        "rows": rows,
        "fit_mesh": get(data, "calibration.report_mesh.elements"),
    }


def variant(run: SavedRun, parameters: str) -> SavedStep | None:
    """The modal-analysis step run with ``as_given`` or ``calibrated`` parameters.

    The study's own mode is step ``modes``; the other one is ``modes-calibrated`` or
    ``modes-as-given``. A step without a result counts by its name.
    """
    steps = run.group("modes")
    for step in steps:
        if step.ok and step.data.get("parameters") == parameters:
            return step
    wanted = "modes-as-given" if parameters == "as_given" else "modes-calibrated"
    named = next((s for s in steps if s.name == wanted), None)
    return named or next((s for s in steps if not s.ok), None)


def modal(run: SavedRun) -> dict[str, Any]:
    """Context of the Table III section (``available`` False when the step has no result)."""
    given, calibrated = variant(run, "as_given"), variant(run, "calibrated")
    if given is None or not given.ok:
        return {"available": False, "step": given}
    cal_ok = calibrated if calibrated is not None and calibrated.ok else None
    data = given.data
    cal = data.get("calibration") or {}
    fit = get(cal_ok.data, "calibration.fit") if cal_ok is not None else cal.get("fit")
    entry = run.manifest["steps"].get(given.name, {})
    shapes = figures.for_result(
        run.paths,
        step=given.name,
        result=given.result,
        digest=entry.get("digest", ""),
        alt="First mode shapes of the beam with and without patches",
        caption="Mode shapes of the first three modes, bare beam and beam with patches.",
    )
    return {
        "available": True,
        "elements": data.get("elements"),
        "parameters": data.get("parameters"),
        "tables": [{"id": c, "title": t, "rows": _table(given, cal_ok, c)} for c, t in COLUMNS],
        "calibrated_step": calibrated,
        "fit": _fit_text(fit) if isinstance(fit, dict) else None,
        "single_fits": [
            _fit_text(f) for f in (cal.get("single_parameter_fits_table3_bare") or {}).values()
        ],
        "measured": _fit_text(cal["measured_fundamental"])
        if isinstance(cal.get("measured_fundamental"), dict)
        else None,
        "inconsistencies": [
            f"{r.get('column')} mode {r.get('mode')}: {num(r.get('printed_rad_s'))} rad/s is "
            f"{num(r.get('rad_s_as_hz'))} Hz, printed {num(r.get('printed_hz'))} Hz "
            f"({pct(r.get('relative_difference'))})"
            for r in data.get("table3_inconsistencies") or []
        ],
        "model": [{"name": k, "text": str(v)} for k, v in (data.get("model") or {}).items()],
        "plants": _plants(data),
        "convergence": convergence(data),
        "figure": shapes,
    }


def table3_claims(run: SavedRun, tolerance: float = 0.01) -> list[dict[str, Any]]:
    """Summary rows for the paper's modal claims (Table III, patches raise the frequencies)."""
    given = variant(run, "as_given")
    if given is None or not given.ok:
        reason = given.message if given is not None else "no modal analysis in this run"
        return [
            {
                "claim": "Table III frequencies",
                "where": "Table III",
                "outcome": "not available",
                "evidence": reason,
                "anchor": "modal",
            }
        ]
    d = given.data
    out = []
    for column, label in COLUMNS:
        errors = [abs(e) for e in get(d, f"relative_error.{column}_vs_rad_s", []) or []]
        if not errors:
            continue
        worst = max(range(len(errors)), key=errors.__getitem__)
        ok = errors[worst] <= tolerance
        out.append(
            {
                "claim": f"Table III, {label.lower()}: the first three natural frequencies",
                "where": "Table III",
                "outcome": "reproduced" if ok else "contradicted",
                "evidence": f"Tables I-II as printed give mode {worst + 1} at "
                f"{num(get(d, f'{column}.rad_s.{worst}'))} rad/s against the printed "
                f"{num(get(d, f'paper.{column}_rad_s.{worst}'))} rad/s "
                f"({pct(get(d, f'relative_error.{column}_vs_rad_s.{worst}'))}; "
                f"tolerance {pct(tolerance)})",
                "anchor": "modal",
            }
        )
    measured = get(d, "paper.measured_fundamental_hz")
    first = get(d, "with_patches.hz.0")
    if isinstance(measured, int | float) and isinstance(first, int | float):
        err = rel_error(first, measured)
        about = 0.05
        out.append(
            {
                "claim": "The fundamental frequency is about 1.6 Hz, as measured (Section V)",
                "where": "Section V",
                "outcome": "reproduced"
                if err is not None and abs(err) <= about
                else "contradicted",
                "evidence": f"Tables I-II as printed give {num(first)} Hz with patches against "
                f"the measured {num(measured)} Hz ({pct(err)}; 'about' taken as {pct(about)})",
                "anchor": "modal",
            }
        )
    bare, patched = get(d, "bare.hz", []) or [], get(d, "with_patches.hz", []) or []
    if bare and patched:
        raised = [p > b for b, p in zip(bare, patched, strict=False)]
        out.append(
            {
                "claim": "The bonded patches increase the natural frequencies (Section V)",
                "where": "Section V",
                "outcome": "reproduced" if all(raised) else "contradicted",
                "evidence": "; ".join(
                    f"mode {i + 1}: {num(b)} \u2192 {num(p)} Hz"
                    for i, (b, p) in enumerate(zip(bare, patched, strict=False))
                ),
                "anchor": "modal",
            }
        )
    return out
