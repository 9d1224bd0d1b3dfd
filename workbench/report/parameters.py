"""The report's parameter tables: Tables I and II, plant, controller, scenarios, choices.

Values come from the study as it was run (saved in the manifest); the unit or meaning of each
field comes from the study file's trailing comment, or from :data:`FIELD_NOTES` where the file
has none. The study file's ``CHOICE`` comments are listed where the paper is silent.
"""

from __future__ import annotations

from typing import Any

from workbench.report.fmt import get, num, study_path

#: Meaning and unit of fields whose study-file line carries no comment.
FIELD_NOTES: dict[str, str] = {
    "beam.length": "m, L",
    "beam.width": "m, W",
    "beam.thickness": "m, T",
    "beam.density": "kg/m^3, rho",
    "beam.youngs_modulus": "N/m^2, E",
    "beam.elements": "number of finite elements",
    "patch.start": "m, clamped-side edge from the clamp",
    "patch.length": "m",
    "patch.width": "m",
    "patch.thickness": "m, t_p",
    "patch.face": "face of the beam",
    "patch.youngs_modulus": "N/m^2, E_p",
    "patch.density": "kg/m^3, rho_p",
    "patch.d31": "m/V",
    "patch.permittivity": "F/m, epsilon_3",
    "plant.damping_ratio": "modal damping ratio of every mode",
    "plant.design_modes": "modes in the design model",
    "plant.truth_modes": "modes in the truth model",
    "plant.output": "measured output",
    "calibration.mode": "as_given or calibrated",
    "calibration.parameter": "parameter fitted when calibrated",
    "calibration.target": "frequencies fitted",
    "calibration.modes": "modes in the fit",
    "mrac.reference_den": "W_m(s) denominator",
    "mrac.filter_input": "signal driving the w1 filter",
    "mrac.filters_before_on": "filters run before control switches on",
    "smc.lam": "lambda in s = de1/dt + lambda e1 (eq 32)",
    "smc.a": "a in -eta tanh(a s) (eq 35)",
    "smc.derivative": "how de1/dt is obtained",
    "simulation.method": "integrator",
    "simulation.jit": "JIT-compile the simulator",
    "simulation.divergence_threshold": "state magnitude counted as divergence",
    "worstcase.plant": "plant searched",
    "worstcase.rate_bound": "V/s, bound on |dd/dt| (none if empty)",
    "worstcase.energy_bound": "V^2 s, bound on the energy of d (none if empty)",
    "worstcase.starts": "multi-start count",
    "worstcase.budget": "simulations per search",
}

_GROUPS = (
    ("table1", "Table I: the beam", "beam", ("patches",)),
    ("plant", "Plant model", "plant", ()),
    ("calibration", "Frequency calibration", "calibration", ()),
    ("mrac", "Adaptive controller (MRAC, eqs 15-17, 30-31, 36)", "mrac", ()),
    ("smc", "Sliding-mode compensator (eqs 32-35)", "smc", ()),
    ("simulation", "Simulation", "simulation", ()),
    ("worstcase", "Worst-case disturbance", "worstcase", ()),
)


def _note(notes: dict[str, str], path: str, generic: str | None = None) -> str:
    return notes.get(path) or FIELD_NOTES.get(path) or FIELD_NOTES.get(generic or "", "")


def _rows(section: Any, prefix: str, notes: dict[str, str], skip: tuple[str, ...]) -> list[dict]:
    rows = []
    for key, value in (section or {}).items():
        if key in skip or isinstance(value, dict):
            continue
        path = f"{prefix}.{key}"
        rows.append(
            {"field": path, "name": key, "value": num(value, 6), "note": _note(notes, path)}
        )
    return rows


def _patches(dump: dict[str, Any], notes: dict[str, str]) -> dict[str, Any]:
    act = get(dump, "beam.patches.actuator", {}) or {}
    sen = get(dump, "beam.patches.sensor", {}) or {}
    rows = []
    for key in list(act) or list(sen):
        a_path, s_path = f"beam.patches.actuator.{key}", f"beam.patches.sensor.{key}"
        rows.append(
            {
                "name": key,
                "actuator": num(act.get(key), 6),
                "sensor": num(sen.get(key), 6),
                "note": _note(notes, a_path, f"patch.{key}") or _note(notes, s_path),
            }
        )
    return {"title": "Table II: the PZT patches", "rows": rows}


def _excitation(ex: dict[str, Any]) -> str:
    kind = ex.get("kind", "none")
    if kind == "none":
        return "none"
    span = f"{num(ex.get('start'))}-{num(ex.get('stop'))} s"
    amp = f"{num(ex.get('amplitude'))} V"
    if kind == "natural":
        return f"sine at natural frequency {ex.get('mode', 1)}, {amp}, {span}"
    if kind == "chirp":
        return f"chirp {num(ex.get('f0_hz'))} -> {num(ex.get('f1_hz'))} Hz, {amp}, {span}"
    return f"{kind} {num(ex.get('frequency_hz'))} Hz, {amp}, {span}"


def _scenarios(dump: dict[str, Any]) -> list[dict[str, Any]]:
    rows = []
    default_eta = get(dump, "smc.eta")
    for name, sc in (dump.get("scenarios") or {}).items():
        noise = sc.get("noise")
        ref = sc.get("reference") or {}
        rows.append(
            {
                "name": name,
                "description": sc.get("description", ""),
                "duration": num(sc.get("duration")),
                "control_on": num(sc.get("control_on")),
                "plant": sc.get("plant", ""),
                "eta": num(sc.get("eta") if sc.get("eta") is not None else default_eta),
                "excitation": _excitation(sc.get("excitation") or {}),
                "noise": "none"
                if not noise
                else f"power {num(noise.get('power'))}, sample {num(noise.get('sample_time'))} s, "
                f"seed {noise.get('seed')}",
                "reference": ref.get("kind", "zero")
                + ("" if ref.get("kind", "zero") == "zero" else f" {num(ref.get('amplitude'))}"),
            }
        )
    return rows


def _section_label(section: str, captions: dict[str, str]) -> str:
    if section in captions:
        return captions[section]
    top = section.split(".")[0]
    return captions.get(top, top or "study")


def parameters(manifest: dict[str, Any]) -> dict[str, Any]:
    """Context of the parameters section from the manifest's saved study and annotations."""
    dump = manifest.get("study_dump") or {}
    info = manifest.get("study_file") or {}
    notes: dict[str, str] = info.get("fields") or {}
    captions: dict[str, str] = info.get("sections") or {}
    groups = []
    for key, title, prefix, skip in _GROUPS:
        rows = _rows(dump.get(prefix), prefix, notes, skip)
        if rows:
            groups.append({"id": key, "title": title, "rows": rows})
    choices = [
        {
            "where": _section_label(c.get("section", ""), captions)
            + (f" / {c['field']}" if c.get("field") else ""),
            "text": c.get("text", ""),
        }
        for c in info.get("choices") or []
    ]
    remarks = [
        {"where": _section_label(n.get("section", ""), captions), "text": n.get("text", "")}
        for n in info.get("notes") or []
    ]
    source = study_path(info["path"]) if info.get("path") else None
    if source and not info.get("exact"):
        source_note = (
            f"Units and choices are read from {source}; the values shown are those of the "
            "study as run, which differ from that file."
        )
    elif source:
        source_note = f"Values, units and choices as written in {source}."
    else:
        source_note = "The study file was not found: units come from the workbench's field notes."
    return {
        "title": get(dump, "study.title", ""),
        "description": get(dump, "study.description", ""),
        "groups": groups,
        "patches": _patches(dump, notes),
        "scenarios": _scenarios(dump),
        "sweeps": [
            {"param": s.get("param"), "grid": num(s.get("values")), "scenario": s.get("scenario")}
            for s in dump.get("sweeps") or []
        ],
        "choices": choices,
        "remarks": remarks,
        "source_note": source_note,
    }
