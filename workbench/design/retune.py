"""``workbench design [STUDY] --out FILE.toml``: re-tune the controller to certified figures.

Steps: check that the ranges can meet the strict KYP margin at all (else a one-line
:class:`~workbench.errors.ParameterError` naming ``design.kyp_margin_min``); decide how to rank
(:class:`workbench.design.search.Mode`); run the differential evolution
(:mod:`workbench.design.search`); take the Pareto points (worst-case peak against control RMS,
at least five) and re-evaluate them and the input design with the full gradient search; choose
the best; check it over the uncertainty box (:mod:`workbench.design.robust`); write the
redesigned study file (:mod:`workbench.design.studyfile`) and the design result beside it
(``FILE.json``), both atomically and only when everything succeeded.
"""

from __future__ import annotations

import itertools
import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from workbench.design import journal
from workbench.design.evaluate import SEARCH_BUDGET, evaluate_task
from workbench.design.margin import kyp_margin
from workbench.design.ranking import rank_by_bound, store_certificate
from workbench.design.search import Mode, pareto_layers, peak_of, score, search
from workbench.design.space import current, free, overrides
from workbench.design.studyfile import redesign_header, redesign_text
from workbench.errors import ParameterError
from workbench.results.outputs import atomic_write_files, check_output_file
from workbench.results.record import Result
from workbench.study.model import Study
from workbench.study.text import with_header

PARETO_MIN = 5
PARETO_MAX = 6
FIGURES = ("p0", "zeta_m", "omega_m", "lam", "eta", "a", "gamma_scale", "theta0_scale")


def check_margin_reachable(study: Study) -> dict[str, Any]:
    """The best proven KYP margin on a 3-point grid of the (p0, zeta_m, omega_m) ranges.

    Raises a ParameterError naming ``design.kyp_margin_min`` when no grid point reaches it.
    The strict condition is monotone in none of the three, so a grid is a screen, not a
    proof; the search itself decides every candidate exactly.
    """
    base = current(study)
    axes = []
    for name in ("p0", "zeta_m", "omega_m"):
        lo, hi = study.design.ranges.get(name, (base[name], base[name]))
        axes.append(sorted({lo, 0.5 * (lo + hi), hi}))
    k_m = float(study.mrac.reference_num[0])
    best: tuple[float, tuple[float, float, float]] = (-math.inf, (0.0, 0.0, 0.0))
    for p0, z, w in itertools.product(*axes):
        m = kyp_margin(k_m=k_m, p0=p0, b1=2 * z * w, b0=w * w).margin
        value = -math.inf if m is None else m
        if value > best[0]:
            best = (value, (p0, z, w))
    need = study.design.kyp_margin_min
    if best[0] < need:
        p0, z, w = best[1]
        got = "none proven" if best[0] == -math.inf else f"at most {best[0]:.3g}"
        raise ParameterError(
            f"design.kyp_margin_min must be reachable in design.ranges, got {need:g} but the "
            f"strict KYP margin is {got} (best at p0 = {p0:g}, zeta_m = {z:g}, omega_m = {w:g})"
        )
    return {
        "best_margin": best[0],
        "at": dict(zip(("p0", "zeta_m", "omega_m"), best[1], strict=True)),
    }


def _no_feasible(records: list[dict[str, Any]], mode: Mode) -> ParameterError:
    counts: dict[str, int] = {}
    for r in records:
        for name in r.get("violated", []) or ["certified bound"]:
            counts[name] = counts.get(name, 0) + 1
    worst = max(counts, key=lambda k: counts[k]) if counts else "design.ranges"
    limit = {
        "design.kyp_margin_min": "the strict KYP margin",
        "design.control_peak_v": "the actuator limit on |u| in Figs 2-6",
    }.get(worst, worst)
    return ParameterError(
        f"{worst} must be met by some design in design.ranges, got none: {limit} failed for "
        f"{counts.get(worst, 0)} of {len(records)} candidates (mode: {mode.used})"
    )


def _point_record(rec: dict[str, Any], mode: Mode) -> dict[str, Any]:
    keys = (
        "parameters",
        "bound",
        "found",
        "kyp_margin",
        "control_peak_v",
        "control_rms",
    )
    out = {k: rec.get(k) for k in keys}
    out["certified"] = bool(rec.get("bound_details") and rec["bound_details"]["certified"])
    out["bound_details"] = rec.get("bound_details")
    out["found_method"] = rec.get("found_method")
    out["objective"] = (
        peak_of(rec, mode) if mode.objective != "control_rms" else rec.get("control_rms")
    )
    out["feasible"] = score(rec, mode) < 1e3 and not rec.get("violated")
    out["violated"] = list(rec.get("violated", []))
    return out


def _mode(study: Study, paper: dict[str, Any]) -> Mode:
    reference = paper.get("found") if study.design.objective == "control_rms" else None
    return Mode(study.design.objective, reference)


def design(
    study: Study,
    *,
    executor: str = "local",
    scheduler: str | None = None,
    workers: int | None = None,
    quiet: bool = False,
) -> tuple[dict[str, Any], dict[str, Any]]:
    """The whole design run: the JSON data and the chosen candidate's record."""
    data, best, _paper, _mode = _design(
        study, executor=executor, scheduler=scheduler, workers=workers, quiet=quiet
    )
    return data, best


def _design(
    study: Study,
    *,
    executor: str = "local",
    scheduler: str | None = None,
    workers: int | None = None,
    quiet: bool = False,
    certify_paper: bool = True,
) -> tuple[dict[str, Any], dict[str, Any], dict[str, Any], Mode]:
    """:func:`design`, also returning the input design's record and the ranking mode.

    Without *certify_paper* the input design is not certified here (its bound ranks nothing,
    it is only reported): the caller certifies it later, in a batch that has a core to spare
    (:func:`_designed`), and rebuilds ``data["paper"]`` with :func:`_point_record`.
    """
    t0 = time.perf_counter()
    names = free(study)
    if not names:
        raise ParameterError(
            "design.ranges must give at least one parameter a range with low < high, got none"
        )
    reach = check_margin_reachable(study)
    opts: dict[str, Any] = {
        "executor": executor,
        "scheduler": scheduler,
        "workers": workers,
        "quiet": quiet,
    }
    paper = evaluate_task((study, None, SEARCH_BUDGET, False, False))
    mode = _mode(study, paper)
    found = search(study, mode=mode, executor=executor, scheduler=scheduler, workers=workers)
    records = found["records"]
    feasible = [r for r in records if score(r, mode) < 1e3]
    if not feasible:
        raise _no_feasible(records, mode)
    pts = [(float(peak_of(r, mode) or math.inf), float(r["control_rms"])) for r in feasible]
    final = [feasible[i] for i in pareto_layers(pts, PARETO_MIN)[:PARETO_MAX]]
    best = min(feasible, key=lambda r: score(r, mode))
    if best not in final:
        final.insert(0, best)
    ranking = rank_by_bound(study, paper, final, feasible, mode, opts, certify_paper)
    certified = [r for r in [*final, *ranking["extra"]] if r["bound"] is not None]
    if certified and study.design.objective == "certified_peak":
        best = min(certified, key=lambda r: float(r["bound"]))
        if best not in final:
            final.insert(0, best)
    pareto = [_point_record(r, mode) for r in final]
    pareto.sort(key=lambda p: (p["objective"] is None, p["objective"] or 0.0))
    chosen = _point_record(best, mode)
    return (
        {
            "objective": study.design.objective,
            "objective_used": mode.used,
            "controller": "mrac_smc",
            "dbar": study.worstcase.dbar,
            "horizon_s": study.worstcase.horizon,
            "pareto": pareto,
            "chosen": chosen,
            "paper": _point_record(paper, mode),
            "limits": {
                "control_peak_v": study.design.control_peak_v,
                "kyp_margin_min": study.design.kyp_margin_min,
            },
            "ranges": {k: list(v) for k, v in study.design.ranges.items()},
            "free_parameters": names,
            "margin_screen": reach,
            "optimiser": {
                "name": "scipy.optimize.differential_evolution",
                "seed": study.design.seed,
                "population": found["population"],
                "generations": found["generations"],
                "evaluations": len(records),
                "search_worst_case": "one simulation of the linearised worst signal per candidate",
                "search_ranking": mode.used,
                "chosen_worst_case": f"gradient search (ocp), budget {SEARCH_BUDGET}",
            },
            "ranking": ranking["summary"],
            "wall_s_search": time.perf_counter() - t0,
        },
        best,
        paper,
        mode,
    )


NOTE = "workbench design, seed {seed}, ranked by {used}"


def _same(a: Any, b: Any) -> bool:
    return bool(np.allclose(np.asarray(a, float), np.asarray(b, float), rtol=1e-12, atol=0))


def retune(
    *,
    study: Study,
    out: Path,
    executor: str = "local",
    scheduler: str | None = None,
    workers: int | None = None,
    box_budget: int | None = None,
) -> Result:
    """Run :func:`design`, check robustness, and write ``out`` (study) and ``out.json``.

    *box_budget*: at most this many sub-box certificates for the bound over the uncertainty
    box (:func:`workbench.worstcase.certify.box.branch_and_bound.box_bound`, default
    :data:`~workbench.design.robust.BOX_BUDGET`; the tightening stops at the gap
    :data:`~workbench.design.robust.GAP` to the found worst peak).
    """

    out = Path(out)
    if out.suffix != ".toml":
        raise ParameterError(f"--out must be a .toml file, got {str(out)!r}")
    if out.exists() and out.is_dir():
        raise ParameterError(f"--out must be a file path, got the folder {str(out)!r}")
    # before designing: both files are new or an earlier redesign's, and their folder writable
    check_output_file(out, ours=lambda path: _written_here(path.with_suffix(".json")))
    check_output_file(out.with_suffix(".json"), ours=_written_here)
    t0 = time.perf_counter()
    with journal.active(journal.journal_path(out)) as finished:
        result, text = _designed(
            study,
            out,
            executor=executor,
            scheduler=scheduler,
            workers=workers,
            box_budget=box_budget,
            t0=t0,
        )
    doc = json.dumps(result.document(), indent=1, allow_nan=False) + "\n"
    try:  # both files or neither: a full disk leaves the previous pair as it was
        payloads = {out.with_suffix(".json"): doc.encode("utf-8"), out: text.encode("utf-8")}
        atomic_write_files(payloads, mode=0o644)  # a study is meant to be read
    except OSError as exc:
        raise ParameterError(f"--out must be a writable path, got {str(out)!r} ({exc})") from None
    finished.remove()
    return result


def _designed(
    study: Study,
    out: Path,
    *,
    executor: str,
    scheduler: str | None,
    workers: int | None,
    box_budget: int | None,
    t0: float,
) -> tuple[Result, str]:
    """The design, its robustness over the box, and the study text: ``(result, text)``."""
    from workbench.design.robust import robustness

    data, best, paper, mode = _design(
        study, executor=executor, scheduler=scheduler, workers=workers, certify_paper=False
    )
    values = best["parameters"]
    base = overrides(study, current(study))
    base.update({k: study.eta_for(k.split(".")[1]) for k in base if k.startswith("scenarios.")})
    changes: dict[str, Any] = {
        k: v for k, v in overrides(study, values).items() if not _same(v, base.get(k))
    }
    name = f"{study.name}-redesign" if not study.name.endswith("-redesign") else study.name
    changes["study.name"] = name
    note = NOTE.format(used=data["objective_used"], seed=study.design.seed)
    notes = {k: note for k in changes}
    notes["study.name"] = f"the redesign of {study.name!r} by workbench design"
    text = redesign_text(study, changes, notes)
    import tomllib

    from workbench.study.model import study_from_dict

    redesigned = study_from_dict(tomllib.loads(text))
    data["robust"] = robustness(
        redesigned,
        budget=SEARCH_BUDGET,
        box_budget=box_budget,
        executor=executor,
        scheduler=scheduler,
        workers=workers,
        also=[(study, None, True)],  # the input design's certificate, beside the searches
    )
    store_certificate(paper, data["robust"].pop("also")[0])
    data["paper"] = _point_record(paper, mode)
    nominal = data["robust"].pop("nominal")
    if nominal["found"] >= (data["chosen"]["found"] or 0.0):
        for point_ in [data["chosen"], *[q for q in data["pareto"] if q["parameters"] == values]]:
            point_["found"] = nominal["found"]
            point_["found_method"] = nominal["found_method"]
    data["study_file"] = str(out)
    data["result_file"] = str(out.with_suffix(".json"))
    data["redesign_hash"] = redesigned.hash
    data["wall_s"] = time.perf_counter() - t0
    result = Result.create("design", data, study_name=study.name, study_hash=study.hash)
    header = redesign_header(study, data["objective"], data["objective_used"], result.meta)
    text = with_header(text, header)  # comments only: the redesign's hash is unchanged
    return result, text


def _written_here(result_file: Path) -> bool:
    """Whether *result_file* is the ``.json`` an earlier ``workbench design`` wrote."""
    try:
        doc = json.loads(result_file.read_text())
    except (OSError, ValueError):
        return False
    return isinstance(doc, dict) and "redesign_hash" in doc and "provenance" in doc
