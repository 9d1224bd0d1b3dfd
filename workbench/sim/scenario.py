"""One scenario, every controller, design and truth plants: metrics, the paper's claim, a Result.

``run_scenario(study, name, *, controllers=None, plants=("design", "truth")) -> Result`` is what
``workbench simulate`` prints and saves. Metrics (:func:`metrics`) are taken on the tip
displacement :math:`y_{tip} = C_{tip} x_p` (m), the quantity the paper's figures show:

* ``rms``: :math:`\\sqrt{\\tfrac1N\\sum_k y_{tip}(t_k)^2}` over the whole run (``t = 0`` included);
* ``peak``: :math:`\\max_k |y_{tip}(t_k)|`;
* ``rms_after_on``, ``peak_after_on``: the same over :math:`t_k \\ge` ``control_on``;
* ``control_rms``, ``control_peak``: of the applied input ``u`` (V);
* ``diverged``: true when the run blew up (then the metrics are ``inf``).

The paper's claim (Section V, "adaptive control with sliding mode compensator has better
results than adaptive control without") is judged per plant by :func:`verdict` from
``rms_after_on``: ``holds`` when ``mrac_smc`` is below ``mrac`` by more than 1 %, ``fails``
when above by more than 1 %, ``inconclusive`` in between (or when both diverged).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from workbench.control.loop import ADAPTIVE_CONTROLLERS, CONTROLLERS
from workbench.errors import ParameterError
from workbench.plant.model import Plant
from workbench.results.record import Result
from workbench.runtime.progress import Progress
from workbench.sim.simulate import Trajectory, simulate_scenario
from workbench.study.model import Study

CLAIM = (
    "adaptive control with sliding mode compensator has better results than adaptive control "
    "without"
)
MARGIN = 0.01
METRICS = ("rms", "peak", "rms_after_on", "peak_after_on", "control_rms", "control_peak")


def _rms(v: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(v)))) if v.size else 0.0


def metrics(tr: Trajectory) -> dict[str, Any]:
    """Tip and control metrics of one trajectory (see the module docstring)."""
    if tr.divergence is not None:
        out: dict[str, Any] = {k: float("inf") for k in METRICS}
        return {**out, "diverged": True, "divergence": tr.divergence}
    after = tr.t >= tr.control_on - 1e-12
    return {
        "rms": _rms(tr.tip),
        "peak": float(np.max(np.abs(tr.tip))),
        "rms_after_on": _rms(tr.tip[after]),
        "peak_after_on": float(np.max(np.abs(tr.tip[after]))),
        "control_rms": _rms(tr.u),
        "control_peak": float(np.max(np.abs(tr.u))),
        "diverged": False,
    }


def verdict(by_controller: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """The paper's claim judged from ``rms_after_on`` of ``mrac_smc`` against ``mrac``."""
    if "mrac" not in by_controller or "mrac_smc" not in by_controller:
        return {"claim": CLAIM, "verdict": "inconclusive", "reason": "mrac or mrac_smc not run"}
    a, b = by_controller["mrac"], by_controller["mrac_smc"]
    base = {"claim": CLAIM, "metric": "rms_after_on", "margin": MARGIN}
    if a["diverged"] or b["diverged"]:
        if a["diverged"] and b["diverged"]:
            return {**base, "verdict": "inconclusive", "reason": "both diverged"}
        which = "holds" if a["diverged"] else "fails"
        return {**base, "verdict": which, "reason": "only one of the two diverged"}
    ratio = b["rms_after_on"] / a["rms_after_on"] if a["rms_after_on"] > 0 else float("inf")
    if ratio < 1 - MARGIN:
        word = "holds"
    elif ratio > 1 + MARGIN:
        word = "fails"
    else:
        word = "inconclusive"
    return {
        **base,
        "verdict": word,
        "ratio_mrac_smc_to_mrac": ratio,
        "peak_after_on_ratio": b["peak_after_on"] / a["peak_after_on"]
        if a["peak_after_on"] > 0
        else float("inf"),
        "control_rms_ratio": b["control_rms"] / a["control_rms"]
        if a["control_rms"] > 0
        else float("inf"),
        # not the claim, but context for it: how much adaptation alone adds to theta(0)
        "ratio_mrac_to_fixed": _ratio(by_controller, "mrac", "fixed"),
    }


def _ratio(table: dict[str, dict[str, Any]], top: str, bottom: str) -> float | None:
    if bottom not in table or table[bottom]["diverged"] or table[top]["diverged"]:
        return None
    den = table[bottom]["rms_after_on"]
    return float(table[top]["rms_after_on"] / den) if den > 0 else None


def _plant(study: Study, which: str) -> Plant:
    from workbench.plant.from_study import plant_for

    return plant_for(study, which)


def simulation_order(study: Study, name: str, order: list[str] | tuple[str, ...]) -> list[str]:
    """The plants of scenario *name* in the order they are simulated: *order* (the order their
    results are stored in), reversed for every second scenario of the study.

    The scenario steps of a first ``workbench run`` compute side by side and share their
    compiled loops; simulated in the same order, the second waits at each loop for the first
    to compile it (about 2.5 s of a cold run's worker time, measured by the lock waits). In
    alternating orders they compile different loops first. Only the order of the work changes:
    every simulation is independent, and the result is assembled in *order*.
    """
    names = list(study.scenarios)
    flip = name in names and names.index(name) % 2 == 1
    return list(reversed(order)) if flip else list(order)


def run_scenario(
    study: Study,
    name: str,
    *,
    controllers: tuple[str, ...] | None = None,
    plants: tuple[str, ...] = ("design", "truth"),
    quiet: bool = True,
) -> Result:
    """Simulate scenario *name* for each controller on each plant; see the module docstring.

    The scenario's own plant (``scenarios.<name>.plant``) comes first: its metrics are the
    top-level ``controllers`` and its arrays are stored without prefix (``y_mrac``); the other
    plant's arrays carry its name (``truth_y_mrac``, ``truth_d``).

    Parameters
    ----------
    study : Study
        The study holding the scenario.
    name : str
        A key of ``study.scenarios``.
    controllers : tuple of str, optional
        Controllers to simulate; default every one of
        :data:`workbench.control.loop.CONTROLLERS`.
    plants : tuple of str
        ``"design"`` and/or ``"truth"``.
    quiet : bool
        Without it, a progress line on stderr as each simulation starts
        (``[simulate NAME k/N] CONTROLLER on the PLANT plant ...``).

    Returns
    -------
    Result
        ``kind="simulate"``, the document ``workbench simulate --json`` prints (metrics per
        controller and plant, the verdict on the paper's claim), with the time series as
        arrays.

    Examples
    --------
    >>> import workbench as wb
    >>> study = wb.with_overrides(
    ...     wb.load_study(), {"scenarios.fig2.duration": 2.0, "scenarios.fig2.control_on": 0.5}
    ... )
    >>> result = wb.run_scenario(study, "fig2", controllers=("mrac", "mrac_smc"))
    >>> result.data["plants"]["design"]["verdict"]["verdict"], sorted(result.data["plants"])
    ('holds', ['design', 'truth'])
    """
    sc = study.scenario(name)
    chosen = controllers or CONTROLLERS
    for c in chosen:
        if c not in CONTROLLERS:
            raise ParameterError(f"controller must be one of {', '.join(CONTROLLERS)}, got {c!r}")
    for p in plants:
        if p not in ("design", "truth"):
            raise ParameterError(f"plant must be one of design, truth, got {p!r}")
    order = [sc.plant, *[p for p in plants if p != sc.plant]] if sc.plant in plants else plants
    arrays: dict[str, np.ndarray] = {}
    by_plant: dict[str, Any] = {}
    setup: dict[str, Any] = {}
    progress = Progress(f"simulate {name}", total=len(order) * len(chosen), quiet=quiet)
    # the adaptive loops first: only their dynamics change during a run, so one that
    # becomes too stiff for CVODES fails within seconds, not after the fixed loops' minutes
    adaptive_first = sorted(chosen, key=lambda c: c not in ADAPTIVE_CONTROLLERS)
    runs: dict[tuple[str, str], Trajectory] = {}
    for which in simulation_order(study, name, order):
        plant = _plant(study, which)
        for c in adaptive_first:
            progress.step(f"{c} on the {which} plant ...", force=True)
            runs[which, c] = simulate_scenario(study, name, c, plant=plant)
    for k, which in enumerate(order):
        prefix = "" if k == 0 else f"{which}_"
        table: dict[str, Any] = {}
        setups: dict[str, Any] = {}
        for c in chosen:
            tr = runs[which, c]
            table[c] = metrics(tr)
            setups[c] = tr.setup
            if f"{prefix}t" not in arrays:
                arrays[f"{prefix}t"] = tr.t
                arrays[f"{prefix}d"] = tr.d
                arrays[f"{prefix}r"] = tr.r
            for key, val in (("y", tr.y), ("u", tr.u), ("tip", tr.tip), ("theta", tr.theta)):
                arrays[f"{prefix}{key}_{c}"] = val
        main = setups.get("mrac_smc") or next(iter(setups.values()))
        plant_setup = {"plant": main["plant"], "controller": main["controller"]}
        by_plant[which] = {"controllers": table, "verdict": verdict(table), "setup": plant_setup}
        if k == 0:
            setup = plant_setup
    first = order[0]
    data = {
        "scenario": name,
        "description": sc.description,
        "plant": first,
        "controllers": by_plant[first]["controllers"],
        "verdict": {p: by_plant[p]["verdict"] for p in order},
        "plants": by_plant,
        "setup": setup,
        "signals": {
            "excitation": sc.excitation.model_dump(mode="json"),
            "noise": None if sc.noise is None else sc.noise.model_dump(mode="json"),
            "reference": sc.reference.model_dump(mode="json"),
            "eta": study.eta_for(name),
            "duration_s": sc.duration,
            "dt_s": study.simulation.dt,
            "output_dt_s": study.simulation.output_dt,
            "method": study.simulation.method,
            "input_hold": "zero-order hold per step, sampled at the step midpoint",
        },
        "metric_quantity": "tip displacement C_tip x_p (m); control u (V)",
    }
    return Result.create(
        "simulate", data, study_name=study.name, study_hash=study.hash, arrays=arrays
    )
