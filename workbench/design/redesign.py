"""The committed redesign of a study, as ``workbench run`` uses it (no search is rerun).

A study whose ``design.redesign`` names a study file (and ``design.result`` the design result
``workbench design`` wrote beside it; both relative to the study's folder) gets these steps
(:func:`workbench.pipeline.run.redesign_steps`), each computed by a function here:

``redesign-result``     the saved design result (Pareto points, limits, robustness), read back;
``redesign-claims``     every claim of ``workbench prove`` on the redesigned study;
``redesign-bound``      the certified worst-case bound of ``mrac_smc`` on the redesign, and the
                        peak of the linearised worst signal (a lower bound);
``redesign-scenarios``  ``mrac_smc`` in every scenario, for the input design and the redesign,
                        on the design plant (the traces the report overlays).
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import numpy as np

from workbench.errors import ParameterError
from workbench.results.record import Result
from workbench.study.model import DEFAULT_STUDY, Study, load_study


def folder_of(study: Study) -> Path:
    """The folder of *study*'s file (found by content), else the packaged ``studies/``."""
    from workbench.study.text import find_study_file

    path, _ = find_study_file(study)
    return path.parent if path is not None else DEFAULT_STUDY.parent


def files(study: Study) -> tuple[Path, Path | None] | None:
    """Paths of the committed redesign and its design result, or None when none is named."""
    d = study.design
    if d.redesign is None:
        return None
    base = folder_of(study)
    return base / d.redesign, (base / d.result) if d.result else None


def load_redesign(study: Study) -> Study:
    """The committed redesign of *study* (a ParameterError naming the field if it is missing)."""
    found = files(study)
    if found is None:
        raise ParameterError("design.redesign must name a study file, got none")
    path, _ = found
    if not path.is_file():
        raise ParameterError(
            f"design.redesign must be an existing study file, got {str(path)!r} (not found); "
            "write it with `workbench design --out`"
        )
    return load_study(path)


def file_digest(path: Path | None) -> str:
    """The first 16 hex digits of the SHA-256 of *path* ("" when there is no such file)."""
    if path is None or not path.is_file():
        return ""
    return hashlib.sha256(path.read_bytes()).hexdigest()[:16]


def result_step(*, study: Study, digest: str = "") -> Result:
    """``redesign-result``: the design result file, as a Result (kind ``design``)."""
    found = files(study)
    if found is None or found[1] is None:
        raise ParameterError("design.result must name the design result file, got none")
    path = found[1]
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ParameterError(
            f"design.result must be a readable JSON file, got {str(path)!r} ({exc})"
        ) from None
    doc.pop("provenance", None)
    doc["file_digest"] = digest or file_digest(path)
    return Result.create("design", doc, study_name=study.name, study_hash=study.hash)


def claims_step(*, study: Study) -> Result:
    """``redesign-claims``: ``workbench prove`` on the redesign."""
    from workbench.verify.claims import check_claims

    redesign = load_redesign(study)
    result = check_claims(study=redesign)
    data = {**result.data, "redesign": redesign.name, "redesign_hash": redesign.hash}
    return Result.create("redesign-prove", data, study_name=study.name, study_hash=study.hash)


def bound_step(*, study: Study) -> Result:
    """``redesign-bound``: certified bound and linearised-signal peak of ``mrac_smc``."""
    from workbench.design.evaluate import worst_case
    from workbench.design.margin import design_margin

    redesign = load_redesign(study)
    wc = worst_case(redesign, budget=1, certify=True)
    data = {
        "redesign": redesign.name,
        "controller": "mrac_smc",
        "dbar": redesign.worstcase.dbar,
        "horizon_s": redesign.worstcase.horizon,
        "found": wc["found"],
        "found_method": wc["found_method"],
        "bound": wc["certificate"]["bound"],
        "bound_details": wc["certificate"],
        "kyp": design_margin(redesign.mrac).to_dict(),
        "paper_kyp": design_margin(study.mrac).to_dict(),
    }
    return Result.create("redesign-bound", data, study_name=study.name, study_hash=study.hash)


def scenarios_step(*, study: Study) -> Result:
    """``redesign-scenarios``: ``mrac_smc`` tip and control, input design and redesign."""
    from workbench.sim.scenario import metrics
    from workbench.sim.simulate import simulate_scenario

    redesign = load_redesign(study)
    arrays: dict[str, np.ndarray] = {}
    table: dict[str, Any] = {}
    for name in redesign.scenarios:
        if name not in study.scenarios:
            continue
        row = {}
        for which, s in (("paper", study), ("redesign", redesign)):
            tr = simulate_scenario(s, name, "mrac_smc", jit=False)
            m = metrics(tr)
            row[which] = {k: m[k] for k in ("peak_after_on", "rms_after_on", "control_peak")}
            row[which]["control_rms"] = m["control_rms"]
            row[which]["eta"] = s.eta_for(name)
            arrays[f"{name}_t"] = tr.t
            arrays[f"{name}_tip_{which}"] = tr.tip
            arrays[f"{name}_u_{which}"] = tr.u
        table[name] = row
    peak = max((r["redesign"]["control_peak"] for r in table.values()), default=0.0)
    data = {
        "redesign": redesign.name,
        "scenarios": table,
        "control_peak_v": peak,
        "limit_v": redesign.design.control_peak_v,
        "within_limit": bool(peak <= redesign.design.control_peak_v),
    }
    return Result.create(
        "redesign-scenarios", data, study_name=study.name, study_hash=study.hash, arrays=arrays
    )
