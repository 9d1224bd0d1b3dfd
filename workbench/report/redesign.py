"""The report's "A certified redesign" section, from the ``redesign-*`` steps of a run."""

from __future__ import annotations

from typing import Any

from workbench.report import figures
from workbench.report.fmt import num, outcome, text
from workbench.report.saved import SavedRun

FIGURES = (
    ("bound", "certified bound of mrac_smc (V)"),
    ("found", "worst-case peak found (V)"),
    ("kyp_margin", "strict KYP margin (proven)"),
    ("control_peak_v", "control peak, Figs 2-6 (V)"),
    ("control_rms", "control RMS, Figs 2-6 (V)"),
)
PARAMETERS = ("p0", "zeta_m", "omega_m", "lam", "eta", "a", "gamma_scale", "theta0_scale")


def _figure(run: SavedRun, step: str, module_name: str, draw: str, alt: str, caption: str) -> Any:
    saved = run.first(step)
    entry = run.manifest["steps"].get(step, {})
    return figures.named(
        run.paths,
        module=module_name,
        name=draw,
        step=step,
        result=None if saved is None else saved.result,
        digest=entry.get("digest", ""),
        alt=alt,
        caption=caption,
    )


def _claims(run: SavedRun) -> list[dict[str, Any]]:
    paper = run.first("prove")
    ours = run.first("redesign-claims")
    by_id: dict[str, dict[str, Any]] = {}
    for which, step in (("paper", paper), ("redesign", ours)):
        if step is None or not step.ok:
            continue
        for c in step.data.get("claims") or []:
            row = by_id.setdefault(str(c.get("id")), {"id": str(c.get("id")), "paper": None})
            row[which] = {
                "verdict": str(c.get("verdict", "")),
                "outcome": outcome(c.get("verdict")),
                "margin": num(c.get("margin")),
            }
    return [{"redesign": None, **r} for r in by_id.values()]


def redesign(run: SavedRun) -> dict[str, Any]:
    """Context of the section (``available`` False when the study names no redesign)."""
    steps = {s.name: s for s in run.group("redesign")}
    if not steps:
        return {"available": False, "steps": []}
    result = steps.get("redesign-result")
    data = result.data if result is not None and result.ok else {}
    bound = steps.get("redesign-bound")
    scen = steps.get("redesign-scenarios")
    paper, chosen = data.get("paper") or {}, data.get("chosen") or {}
    rows = [
        {"name": label, "paper": num(paper.get(key)), "chosen": num(chosen.get(key))}
        for key, label in FIGURES
    ]
    params = [
        {
            "name": key,
            "paper": num((paper.get("parameters") or {}).get(key)),
            "chosen": num((chosen.get("parameters") or {}).get(key)),
        }
        for key in PARAMETERS
    ]
    robust = data.get("robust") or {}
    box = robust.get("bound") or {}
    worst_box = box.get("worst_box") or {}
    bdata = bound.data if bound is not None and bound.ok else {}
    sdata = scen.data if scen is not None and scen.ok else {}
    details = bdata.get("bound_details") or {}
    return {
        "available": True,
        "steps": list(steps.values()),
        "missing": [s for s in steps.values() if not s.ok],
        "objective": data.get("objective", ""),
        "objective_used": data.get("objective_used", ""),
        "optimiser": data.get("optimiser") or {},
        "rows": rows,
        "parameters": params,
        "pareto_count": len(data.get("pareto") or []),
        "limits": data.get("limits") or {},
        "wall_s": num(data.get("wall_s")),
        "robust": {
            "certified": bool(robust.get("certified")),
            "kyp": robust.get("kyp") or {},
            "bound": box,
            "worst_plant": robust.get("worst_plant") or {},
            "box": robust.get("box") or {},
            "box_bound": num(box.get("bound")),
            "worst_box": ", ".join(
                f"{label} x{num(worst_box[key][0])}-{num(worst_box[key][1])}"
                for label, key in (
                    ("frequency", "omega_scale"),
                    ("damping", "zeta_scale"),
                    ("k_p", "kp_scale"),
                )
                if key in worst_box
            ),
            "worst_found": num((robust.get("worst_plant") or {}).get("found")),
        },
        "bound": {
            "value": num(bdata.get("bound")),
            "certified": bool(details.get("certified")),
            "method": text(details.get("method")),
            "reason": text(details.get("reason")),
            "found": num(bdata.get("found")),
            "kyp_margin": num((bdata.get("kyp") or {}).get("margin")),
            "kyp_reason": text((bdata.get("kyp") or {}).get("reason")),
        },
        "effort": {
            "peak": num(sdata.get("control_peak_v")),
            "limit": num(sdata.get("limit_v")),
            "within": sdata.get("within_limit"),
            "scenarios": [
                {
                    "name": name,
                    "paper_rms": num(r["paper"]["rms_after_on"] * 1e3, 4),
                    "redesign_rms": num(r["redesign"]["rms_after_on"] * 1e3, 4),
                    "paper_u": num(r["paper"]["control_peak"], 4),
                    "redesign_u": num(r["redesign"]["control_peak"], 4),
                }
                for name, r in (sdata.get("scenarios") or {}).items()
            ],
        },
        "claims": _claims(run),
        "pareto_figure": _figure(
            run,
            "redesign-result",
            "redesign",
            "pareto_figure",
            "Worst-case peak against control RMS of the Pareto points, the paper's design marked",
            "Pareto points of workbench design: worst-case peak of mrac_smc against control "
            "effort; the paper's design is the red square.",
        ),
        "overlay_figure": _figure(
            run,
            "redesign-scenarios",
            "redesign",
            "overlay_figure",
            "Tip and control of mrac_smc in Figs 2-6, paper's design and redesign",
            "Figs 2-6 with adaptive control + SMC: the paper's design (red) and the redesign "
            "(green); dashed: the actuator limit.",
        ),
    }
