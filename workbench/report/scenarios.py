"""The report's Figs 2-6 section: one figure and metrics tables per scenario, and the verdicts."""

from __future__ import annotations

from typing import Any

from workbench.report import figures
from workbench.report.fmt import get, num, outcome
from workbench.report.saved import SavedRun, SavedStep

LABELS = {
    "open_loop": "open loop",
    "fixed": "non-adaptive (theta fixed)",
    "fixed_smc": "non-adaptive + SMC",
    "mrac": "adaptive (MRAC)",
    "mrac_smc": "adaptive + SMC",
    "ideal": "ideal (theta = theta*)",
}
#: (key, header, scale, unit): tip metrics are saved in m and shown in mm.
METRICS = (
    ("rms", "rms", 1e3, "mm"),
    ("peak", "peak", 1e3, "mm"),
    ("rms_after_on", "rms after on", 1e3, "mm"),
    ("peak_after_on", "peak after on", 1e3, "mm"),
    ("control_rms", "control rms", 1.0, "V"),
    ("control_peak", "control peak", 1.0, "V"),
)


def _scaled(value: Any, scale: float) -> str:
    if isinstance(value, int | float) and not isinstance(value, bool):
        return num(value * scale, 4)
    return num(value)


def _ordered(controllers: dict[str, Any]) -> list[str]:
    """Controllers in the paper's order (saved JSON sorts keys alphabetically)."""
    known = [c for c in LABELS if c in controllers]
    return known + sorted(c for c in controllers if c not in LABELS)


def _metrics_rows(controllers: dict[str, Any]) -> list[dict[str, Any]]:
    rows = []
    for name in _ordered(controllers):
        m = controllers[name] or {}
        rows.append(
            {
                "controller": LABELS.get(name, name),
                "key": name,
                "cells": [_scaled(m.get(k), s) for k, _, s, _ in METRICS],
                "diverged": bool(m.get("diverged")),
                "divergence": num(m.get("divergence")) if m.get("divergence") else "",
            }
        )
    return rows


def _verdict_text(v: dict[str, Any]) -> str:
    parts = [str(v.get("reason", ""))] if v.get("reason") else []
    if "ratio_mrac_smc_to_mrac" in v:
        parts.append(
            f"{v.get('metric', 'rms_after_on')} of adaptive + SMC / adaptive = "
            f"{num(v['ratio_mrac_smc_to_mrac'], 4)} (margin {num(v.get('margin'))})"
        )
    if "peak_after_on_ratio" in v:
        parts.append(f"peak ratio {num(v['peak_after_on_ratio'], 4)}")
    if "control_rms_ratio" in v:
        parts.append(f"control rms ratio {num(v['control_rms_ratio'], 4)}")
    return "; ".join(parts)


def _scenario(run: SavedRun, step: SavedStep) -> dict[str, Any]:
    name = step.name.removeprefix("simulate-")
    if not step.ok:
        return {"name": name, "available": False, "step": step, "description": ""}
    data = step.data
    entry = run.manifest["steps"].get(step.name, {})
    plants = data.get("plants") or {
        data.get("plant", "design"): {"controllers": data.get("controllers", {})}
    }
    blocks = []
    for which, block in plants.items():
        v = get(data, f"verdict.{which}") or block.get("verdict") or {}
        blocks.append(
            {
                "plant": which,
                "rows": _metrics_rows(block.get("controllers") or {}),
                "verdict": v.get("verdict", "not available"),
                "outcome": outcome(v.get("verdict")),
                "evidence": _verdict_text(v),
            }
        )
    signals = data.get("signals") or {}
    controller = get(data, "setup.controller") or {}
    return {
        "name": name,
        "available": True,
        "description": data.get("description", ""),
        "headers": [f"{h} ({u})" for _, h, _, u in METRICS],
        "blocks": blocks,
        "facts": [
            ("eta", num(signals.get("eta", get(controller, "smc.eta")))),
            ("control on", f"{num(controller.get('control_on_s'))} s"),
            ("duration", f"{num(signals.get('duration_s'))} s"),
            ("integration", f"{signals.get('method', '')}, dt {num(signals.get('dt_s'))} s"),
            ("de1/dt", str(get(controller, "smc.derivative", ""))),
            ("w1 filter input", str(controller.get("filter_input", ""))),
            ("sign(k_p)", num(controller.get("sign_kp"))),
        ],
        "quantity": data.get("metric_quantity", ""),
        "figure": figures.for_result(
            run.paths,
            step=step.name,
            result=step.result,
            digest=entry.get("digest", ""),
            alt=f"Tip response of every controller in scenario {name}",
            caption=data.get("description", ""),
        ),
    }


def scenarios(run: SavedRun) -> list[dict[str, Any]]:
    """Context of every scenario, in run order."""
    return [_scenario(run, s) for s in run.group("simulate")]


def scenario_claims(run: SavedRun) -> list[dict[str, Any]]:
    """Summary rows: per scenario and plant, does adaptive + SMC beat adaptive control?"""
    rows = []
    for step in run.group("simulate"):
        name = step.name.removeprefix("simulate-")
        claim = f"{name}: adaptive control with sliding-mode compensator beats adaptive control"
        if not step.ok:
            rows.append(
                {
                    "claim": claim,
                    "where": "Section V",
                    "outcome": "not available",
                    "evidence": step.message or step.status,
                    "anchor": f"scenario-{name}",
                }
            )
            continue
        for which, v in (step.data.get("verdict") or {}).items():
            controllers = get(step.data, f"plants.{which}.controllers") or {}
            a, b = controllers.get("mrac") or {}, controllers.get("mrac_smc") or {}
            evidence = (
                f"rms after control on: {_scaled(b.get('rms_after_on'), 1e3)} mm with SMC, "
                f"{_scaled(a.get('rms_after_on'), 1e3)} mm without"
            )
            if v.get("reason"):
                evidence += f" ({v['reason']})"
            rows.append(
                {
                    "claim": f"{claim} ({which} plant)",
                    "where": "Section V, "
                    + (f"Fig. {name[3:]}" if name.startswith("fig") else name),
                    "outcome": outcome(v.get("verdict")),
                    "evidence": evidence,
                    "anchor": f"scenario-{name}",
                }
            )
    return rows
