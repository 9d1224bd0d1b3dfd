"""A saved run made of fake step results (the documented shapes), rendered once per session.

The fakes stand in for the modal analysis, scenarios, proofs, worst case, export and sweep so
that the report is tested on fixed content, independent of how long the real steps take; one
step is missing from the build and one fails, as happens while parts are being developed.
"""

from __future__ import annotations

import pickle
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from workbench.pipeline.run import Step, run
from workbench.report import figures
from workbench.results.record import Result
from workbench.results.store import ReportPaths
from workbench.study.model import Study, load_study

from ..session_shared import locked, shared_folder

CLAIM_IDS = (
    "matching",
    "error-model",
    "kyp-as-printed",
    "kyp-rel-deg-2",
    "spr",
    "lyapunov-decrease",
)
PAPER_RAD = ([9.5663, 60.085, 170.17], [10.266, 63.415, 176.96])
COMPUTED_RAD = ([7.605091, 47.67175, 133.6935], [8.827725, 44.76265, 134.5325])
CALIBRATED_RAD = ([9.610061, 60.2397, 168.9398], [10.88123, 58.31, 171.2])


def _freqs(rad: list[float]) -> dict[str, list[float]]:
    return {"rad_s": rad, "hz": [w / (2 * np.pi) for w in rad]}


def fake_modes(*, study: Study) -> Result:
    calibrated = study.calibration.mode == "calibrated"
    bare, patched = CALIBRATED_RAD if calibrated else COMPUTED_RAD
    fit = {
        "parameter": "beam.thickness",
        "initial": 1e-3,
        "fitted": 1.2636e-3,
        "ratio": 1.2636,
        "residual_rms": 0.00516,
        "iterations": 4,
        "converged": True,
    }
    data: dict[str, Any] = {
        "elements": 6,
        "parameters": study.calibration.mode,
        "bare": _freqs(bare),
        "with_patches": _freqs(patched),
        "paper": {
            "bare_rad_s": PAPER_RAD[0],
            "with_patches_rad_s": PAPER_RAD[1],
            "bare_hz": [1.5225, 9.5286, 27.083],
            "with_patches_hz": [1.6339, 10.093, 28.164],
            "measured_fundamental_hz": 1.6,
        },
        "relative_error": {
            "bare_vs_rad_s": [(c - p) / p for c, p in zip(bare, PAPER_RAD[0], strict=True)],
            "with_patches_vs_rad_s": [
                (c - p) / p for c, p in zip(patched, PAPER_RAD[1], strict=True)
            ],
        },
        "plants": {
            "design": {
                "output": "sensor_voltage",
                "k_p": 0.42,
                "sign_kp": 1,
                "relative_degree": 2,
                "dc_gain": 0.0054,
                "natural_frequencies_rad_s": [8.8277],
                "damping_ratios": [0.01],
            }
        },
        "calibration": {
            "mode": study.calibration.mode,
            "single_parameter_fits_table3_bare": {"beam.thickness": fit},
            "measured_fundamental": {**fit, "fitted": 1.1428e-3, "ratio": 1.1428},
            **({"fit": fit} if calibrated else {}),
        },
        "table3_inconsistencies": [
            {
                "column": "bare",
                "mode": 2,
                "printed_rad_s": 60.085,
                "printed_hz": 9.5286,
                "rad_s_as_hz": 9.5628,
                "relative_difference": -0.0036,
            }
        ],
        "model": {"elements": "Euler-Bernoulli, Hermite cubic"},
        "truth_mesh": {
            "truth_plant": "converged",
            "modes": 3,
            "tolerance": 1e-3,
            "converged": True,
            "levels": [
                {
                    "uniform_elements": 6,
                    "elements": 10,
                    "hz": [1.2639, 6.9918, 18.7111],
                    "change": None,
                },
                {
                    "uniform_elements": 12,
                    "elements": 16,
                    "hz": [1.2639, 6.9908, 18.6972],
                    "change": [6.56e-06, 1.43e-04, 7.41e-04],
                },
            ],
        },
    }
    x = np.linspace(0, 0.826, 50)
    arrays = {"x": x, "bare_shapes": np.stack([x**2, x**3, x**4], axis=1)}
    return Result.create("modes", data, study_name=study.name, study_hash=study.hash, arrays=arrays)


def fake_simulate(*, study: Study, scenario: str) -> Result:
    metrics = {
        "open_loop": 2.1e-5,
        "fixed": 1.8e-5,
        "mrac": 1.78e-5,
        "mrac_smc": 1.1e-5,
        "ideal": 0.9e-5,
    }
    controllers = {
        c: {
            "rms": v * 1.1,
            "peak": 7.5e-5,
            "rms_after_on": v,
            "peak_after_on": 7.4e-5,
            "control_rms": 0.1,
            "control_peak": 0.5,
            "diverged": False,
        }
        for c, v in metrics.items()
    }
    verdict = {
        "verdict": "holds",
        "metric": "rms_after_on",
        "margin": 0.01,
        "ratio_mrac_smc_to_mrac": 1.1 / 1.78,
    }
    plants = {
        p: {
            "controllers": controllers,
            "verdict": verdict,
            "setup": {"controller": {"control_on_s": 5.0}},
        }
        for p in ("design", "truth")
    }
    t = np.linspace(0, 2, 201)
    arrays = {"t": t, **{f"tip_{c}": np.sin(5 * t) * v for c, v in metrics.items()}}
    data = {
        "scenario": scenario,
        "description": f"fake {scenario}",
        "plant": "design",
        "controllers": controllers,
        "verdict": {p: verdict for p in plants},
        "plants": plants,
        "setup": {"controller": {"control_on_s": 5.0, "filter_input": "u_p", "sign_kp": 1}},
        "signals": {"eta": 2.0, "duration_s": 40.0, "dt_s": 1e-3, "method": "rk4"},
    }
    return Result.create(
        "simulate", data, study_name=study.name, study_hash=study.hash, arrays=arrays
    )


def failing_simulate(*, study: Study, scenario: str) -> Result:
    raise RuntimeError(f"integrator blew up in {scenario}")


def fake_prove(*, study: Study) -> Result:
    verdicts = ("holds", "holds", "fails", "holds", "holds", "inconclusive")
    claims = [
        {
            "id": cid,
            "equation": f"eq {20 + i}",
            "statement": f"statement of {cid}",
            "verdict": v,
            "margin": 0.01 * (i + 1) * (-1 if v == "fails" else 1),
            "method": "cvxpy CLARABEL and SCS, re-checked in numpy",
            "evidence": {"min_eig_P": 0.1 * i, "residual": 1e-12},
        }
        for i, (cid, v) in enumerate(zip(CLAIM_IDS, verdicts, strict=True))
    ]
    data = {
        "claims": claims,
        "discrepancies": [
            {"equation": "eq 21", "printed": "B_p theta_1*^T", "found": "derived block differs"}
        ],
    }
    return Result.create("prove", data, study_name=study.name, study_hash=study.hash)


def fake_worstcase_studies(*, study: Study) -> Result:
    data = {
        "dbar": 1.0,
        "horizon_s": 20.0,
        "cross": {
            "peaks": {
                "mrac_signal": {"mrac": 0.2153, "mrac_smc": 0.1655},
                "mrac_smc_signal": {"mrac": 0.2134, "mrac_smc": 0.1662},
            },
            "eta": 0.5,
            "scenario_etas": [{"eta": 2.0, "mrac_worst": 0.0876, "own_worst": 0.0903}],
            "smc_helps_against_own_worst": True,
            "smc_helps_against_mrac_worst": True,
            "smc_reduction_own": 0.228,
            "smc_reduction_mrac_worst": 0.231,
        },
        "plants": {"controller": "mrac_smc", "design_worst_on_truth": 0.1725},
        "drift": {
            "controller": "mrac",
            "drift_bound": 1.0,
            "threshold_dbar": 2.453125,
            "bracket": [2.40625, 2.453125],
            "evaluations": [{"dbar": 1.0, "drift": 0.177}, {"dbar": 4.0, "drift": 2.48}],
        },
    }
    return Result.create("worstcase_studies", data, study_name=study.name, study_hash=study.hash)


def fake_worstcase_search(*, study: Study, controller: str, objective: str) -> Result:
    data = {
        "controller": controller,
        "objective": objective,
        "plant": "design",
        "dbar": 1.0,
        "horizon_s": 20.0,
        "found": 0.21626,
        "bound": 0.21634,
        "fraction_of_bound": 0.21626 / 0.21634,
        "bound_details": {"peak": 0.21634, "final": 0.21634},
        "method": "ocp",
        "simulations": 4,
        "wall_s": 0.95,
        "setup": {},
        "resimulation": {"rel_diff": 7e-10},
    }
    return Result.create("worstcase", data, study_name=study.name, study_hash=study.hash)


def fake_worstcase_bounds(*, study: Study) -> Result:
    """The documented shape of ``workbench.pipeline.brackets.bound_brackets``."""

    def row(found: float, bound: float | None, method: str, reason: str | None) -> dict:
        return {
            "found": found,
            "bound": bound,
            "fraction_of_bound": None if bound is None else found / bound,
            "certified": bound is not None,
            "method": method,
            "reason": reason,
            "candidates": {method: bound},
            "region": [None if bound is None else bound * d for d in (0.5, 1.0, 2.0)],
        }

    none = "weakly SPR: Q has a zero eigenvalue"
    data = {
        "controllers": {
            "fixed": row(0.21627, 0.21634, "validated-l1", None),
            "fixed_smc": row(0.16668, 0.17038, "small-gain", None),
            "mrac": row(0.21534, None, "adaptive", none),
            "mrac_smc": row(0.16624, None, "adaptive", none),
        },
        "region_dbar": [0.5, 1.0, 2.0],
        "claim": {
            "statement": "the sliding-mode compensator lowers the worst case",
            "certified": False,
            "bound_mrac_smc": None,
            "found_mrac": 0.21534,
            "reason": f"mrac_smc has no certified bound: {none}",
        },
        "dbar": 1.0,
        "horizon_s": 20.0,
    }
    return Result.create("worstcase_bounds", data, study_name=study.name, study_hash=study.hash)


def fake_export(*, study: Study, fmt: str, out: Path) -> Result:
    out.mkdir(parents=True, exist_ok=True)
    target = out / f"models.{fmt}"
    target.write_text("{}")
    return Result.create(
        "export",
        {"format": fmt, "out": str(out), "files": [str(target)]},
        study_name=study.name,
        study_hash=study.hash,
    )


def fake_sweep(
    *, study: Study, param: list[str], values: list[list[float]], scenario: str
) -> Result:
    points = [
        {
            "index": i,
            "params": {param[0]: v},
            "status": "done",
            "metrics": {"mrac_smc": {"rms_after_on": 1e-5 * (i + 1)}},
        }
        for i, v in enumerate(values[0])
    ]
    data = {"scenario": scenario, "params": param, "points": points}
    return Result.create("sweep", data, study_name=study.name, study_hash=study.hash)


def _tiny_figure(result: Result) -> Any:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(3, 2))
    ax.plot([0, 1, 2], [0, 1, 0])
    ax.set_title(result.kind)
    return fig


def _tiny_files(result: Result, folder: Path) -> list[Path]:
    folder.mkdir(parents=True, exist_ok=True)
    svg = folder / "tiny.svg"
    svg.write_text(
        '<svg xmlns="http://www.w3.org/2000/svg" width="120" height="60">'
        '<rect width="120" height="60" fill="#1f5f99"/></svg>'
    )
    return [svg]


def fake_drawer(module: str, names: tuple[str, ...]) -> tuple[Any, str]:
    """Stand-in for the figure modules: scenarios write files, the others return a Figure."""
    if module == "worstcase":
        return None, "figure module workbench.figures.worstcase not available (fake)"
    return (_tiny_files if module == "scenario" else _tiny_figure), ""


def fake_steps(study: Study, paths: ReportPaths) -> list[Step]:
    from workbench.study.model import with_overrides

    calibrated = with_overrides(study, {"calibration.mode": "calibrated"})
    return [
        Step("modes", "Modal analysis", "modes", (fake_modes,), study),
        Step("modes-calibrated", "Modal analysis, calibrated", "modes", (fake_modes,), calibrated),
        Step(
            "simulate-fig2",
            "Scenario fig2",
            "simulate",
            (fake_simulate,),
            study,
            {"scenario": "fig2"},
        ),
        Step(
            "simulate-fig3",
            "Scenario fig3",
            "simulate",
            (failing_simulate,),
            study,
            {"scenario": "fig3"},
        ),
        Step(
            "simulate-fig6",
            "Scenario fig6",
            "simulate",
            (fake_simulate,),
            study,
            {"scenario": "fig6"},
        ),
        Step("prove", "Proof claims", "prove", (fake_prove,), study),
        Step("worstcase", "Worst-case studies", "worstcase", (fake_worstcase_studies,), study),
        Step(
            "worstcase-bounds",
            "Certified worst-case bounds",
            "worstcase",
            (fake_worstcase_bounds,),
            study,
        ),
        Step(
            "worstcase-fixed",
            "Worst-case search, fixed",
            "worstcase",
            (fake_worstcase_search,),
            study,
            {"controller": "fixed", "objective": "peak"},
        ),
        Step(
            "export-json",
            "Export (json)",
            "export",
            (fake_export,),
            study,
            {"fmt": "json"},
            paths.export / "json",
        ),
        Step(
            "export-mat",
            "Export (mat)",
            "export",
            ("workbench.no_such_module:command",),
            study,
            {"fmt": "mat"},
            paths.export / "mat",
        ),
        Step(
            "sweep-1",
            "Sweep of smc.eta on fig2",
            "sweep",
            (fake_sweep,),
            study,
            {"param": ["smc.eta"], "values": [[1.0, 2.0]], "scenario": "fig2"},
        ),
    ]


@pytest.fixture(scope="session")
def claim_ids() -> tuple[str, ...]:
    """The claim ids the fake proof step returns."""
    return CLAIM_IDS


@dataclass(frozen=True)
class Rendered:
    """The fake run, rendered: where it lives and what the pipeline returned."""

    paths: ReportPaths
    result: Result
    study: Study


@pytest.fixture(scope="session")
def rendered(tmp_path_factory: pytest.TempPathFactory) -> Rendered:
    """The fake run saved and rendered (HTML and PDF) once for the whole session: by the first
    pytest-xdist worker that asks, in a folder they all see; the others wait and read it (the
    tests read the report and never change it)."""
    study = load_study()
    folder = shared_folder(tmp_path_factory, "rendered-report")
    out = folder / "reports"
    paths = ReportPaths.for_study(study.name, out)
    saved = folder / "result.pickle"
    with locked(folder / ".lock"):
        if not saved.exists():
            with pytest.MonkeyPatch.context() as mp:
                mp.setattr(figures, "_drawer", fake_drawer)
                result = run(study, out=out, steps=fake_steps(study, paths), quiet=True)
            partial = saved.with_suffix(".partial")
            partial.write_bytes(pickle.dumps(result))
            partial.replace(saved)
    return Rendered(paths=paths, result=pickle.loads(saved.read_bytes()), study=study)


def _dense_trace(t: np.ndarray, scale: float, seed: int) -> np.ndarray:
    """A tip response as dense as the real ones: three decaying modes plus sensor noise."""
    rng = np.random.default_rng(seed)
    modes = sum(
        a * np.exp(-s * t) * np.sin(2 * np.pi * f * t + p)
        for a, s, f, p in ((1.0, 0.05, 1.4, 0.0), (0.3, 0.2, 9.6, 1.0), (0.1, 0.5, 27.1, 2.0))
    )
    return scale * (modes + 0.05 * rng.standard_normal(t.size))


def dense_simulate(*, study: Study, scenario: str) -> Result:
    """:func:`fake_simulate` with 40 s at 1 kHz on both plants, like the real scenarios."""
    base = fake_simulate(study=study, scenario=scenario)
    t = np.linspace(0.0, 40.0, 40_001)
    arrays: dict[str, np.ndarray] = {"t": t, "truth_t": t}
    for i, c in enumerate(base.data["controllers"]):
        arrays[f"tip_{c}"] = _dense_trace(t, 1e-4 / (i + 1), seed=i)
        arrays[f"truth_tip_{c}"] = _dense_trace(t, 1.2e-4 / (i + 1), seed=10 + i)
    return Result.create(
        "simulate", base.data, study_name=study.name, study_hash=study.hash, arrays=arrays
    )


def dense_worstcase_search(*, study: Study, controller: str, objective: str) -> Result:
    """A worst-case result on a 1/3 ms grid over 20 s (60 000 bang-bang cells), as on truth."""
    base = fake_worstcase_search(study=study, controller=controller, objective=objective)
    grid, n = 1e-3 / 3, 60_000
    t_cells = np.arange(n) * grid
    t = t_cells + grid
    h = np.exp(-0.1 * (20.0 - t)) * (np.sin(9.0 * t) + 0.3 * np.sin(137.0 * t))
    y = 0.2 * np.cumsum(np.abs(h)) * grid * np.sin(9.0 * t)
    arrays = {
        "d_cells": np.sign(h[::-1]),
        "t_cells": t_cells,
        "t": t,
        "y": y,
        "t_cvodes": t,
        "y_cvodes": y,
        "d_bound_signal": np.sign(h[::-1]),
        "history": np.linspace(0.0, 0.2, 3),
    }
    data = {**base.data, "grid_s": grid, "grid_method": "fastest_dynamics"}
    return Result.create(
        "worstcase", data, study_name=study.name, study_hash=study.hash, arrays=arrays
    )


def dense_modes(*, study: Study) -> Result:
    """:func:`fake_modes` with the patched shapes too, on 49 points like the real modes."""
    base = fake_modes(study=study)
    x = np.linspace(0, 0.826, 49)
    bare = np.stack([x**2, x**3 - 0.5 * x**2, x**4 - x**3 + 0.2 * x], axis=1)
    arrays = {"x": x, "bare_shapes": bare, "with_patches_shapes": 1.1 * bare}
    data = {**base.data, "patches": {"p1": {"start": 0.184, "length": 0.046}}}
    return Result.create("modes", data, study_name=study.name, study_hash=study.hash, arrays=arrays)


def dense_prove(*, study: Study) -> Result:
    """:func:`fake_prove` with the SPR-region grid (20 x 20) the real proof step saves."""
    base = fake_prove(study=study)
    zeta, omega = np.linspace(0.005, 0.2, 20), np.linspace(2.0, 25.0, 20)
    spr = 1.0 < 2.0 * zeta[:, None] * omega[None, :]  # p0 < 2 zeta_m omega_m at p0 = 1
    arrays = {
        "spr_region_zeta": zeta,
        "spr_region_omega": omega,
        "spr_region_spr": spr,
        "spr_region_design": np.array([1.0, 0.04975, 10.05]),
    }
    return Result.create(
        "prove", base.data, study_name=study.name, study_hash=study.hash, arrays=arrays
    )


#: Scenario and worst-case figures the dense run draws; ``workbench run`` on the paper's study
#: draws five and two (the weight test adds the ones not drawn, at the size of those drawn).
DENSE_SCENARIOS = ("fig2",)
DENSE_WORSTCASES = ("fixed",)


@pytest.fixture(scope="session")
def dense_rendered(tmp_path_factory: pytest.TempPathFactory) -> Rendered:
    """The fake run with real-sized modes, proof, scenario and worst-case arrays, drawn by the
    real figure modules, HTML only."""
    study = load_study()
    out = tmp_path_factory.mktemp("dense")
    paths = ReportPaths.for_study(study.name, out)
    dense = {"modes": dense_modes, "prove": dense_prove}
    steps = [
        replace(s, targets=(dense[s.name],)) if s.name in dense else s
        for s in fake_steps(study, paths)
        if s.name == "worstcase-bounds" or not s.name.startswith(("simulate", "worst"))
    ]
    steps += [
        Step(
            f"simulate-{n}", f"Scenario {n}", "simulate", (dense_simulate,), study, {"scenario": n}
        )
        for n in DENSE_SCENARIOS
    ]
    steps += [
        Step(
            f"worstcase-{c}",
            f"Worst-case search, {c}",
            "worstcase",
            (dense_worstcase_search,),
            study,
            {"controller": c, "objective": "peak"},
        )
        for c in DENSE_WORSTCASES
    ]
    steps.append(
        Step("worstcase", "Worst-case studies", "worstcase", (fake_worstcase_studies,), study)
    )
    result = run(study, out=out, steps=steps, quiet=True, no_pdf=True)
    return Rendered(paths=paths, result=result, study=study)
