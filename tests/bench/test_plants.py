"""The user-plant benchmark's plants, its summary per controller, and one point run for real
on a short horizon (the benchmark itself is not timed)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from workbench.bench.plants import (
    CONTROLLERS,
    plant_from,
    plant_parameters,
    plant_task,
)
from workbench.bench.registry import BENCHMARKS


def test_the_plants_are_seeded_and_have_the_drawn_modes() -> None:
    """The eigenvalues of each realisation are the drawn modes' (a similarity transform keeps
    them): -zeta w +- i w sqrt(1 - zeta^2), to rounding; the realisation is not modal."""
    params = plant_parameters(4, seed=3)
    assert params == plant_parameters(4, seed=3)
    assert params != plant_parameters(4, seed=4)
    for p in params:
        assert 6.0 <= p["w"][0] <= 10.0 and 25.0 <= p["w"][1] <= 35.0
        assert all(0.005 <= z <= 0.02 for z in p["zeta"])
        plant = plant_from(p)
        got = np.sort_complex(np.linalg.eigvals(np.asarray(plant.A, float)))
        want = np.sort_complex(
            np.array(
                [
                    -z * w + s * 1j * w * np.sqrt(1 - z * z)
                    for w, z in zip(p["w"], p["zeta"], strict=True)
                    for s in (1, -1)
                ]
            )
        )
        assert np.allclose(got, want, rtol=1e-9, atol=1e-9)
        A = np.asarray(plant.A, float)
        assert np.count_nonzero(np.abs(A) > 1e-12) > 6  # not the modal form's 6 entries


def test_the_summary_is_per_controller(monkeypatch: pytest.MonkeyPatch) -> None:
    """Records are split by controller in task order; an interrupted point counts as not
    certified in the overall fraction."""
    from workbench.bench import plants
    from workbench.runtime import executors

    def fake(fn: Any, tasks: Any, **_kw: Any) -> Any:
        out = []
        for i, (_, controller, params) in enumerate(tasks):
            if i == 3:
                out.append(None)  # interrupted before it finished
                continue
            certified = i != 1
            out.append(
                {
                    "controller": controller,
                    "parameters": params,
                    "found": 0.1 * (i + 1),
                    "bound": 0.2 * (i + 1) if certified else None,
                    "certified": certified,
                    "method": "m",
                    "reason": None if certified else "diverges",
                    "search_s": 1.0,
                    "certificate_s": float(i),
                }
            )
        done = tuple(r is not None for r in out)
        return executors.Batch(tuple(out), done, interrupted=False, executor="local", workers=2)

    monkeypatch.setattr(executors, "run_tasks", fake)
    got = plants.certified_plants(plants=2)
    assert [p and p["controller"] for p in got["points"]] == ["mrac", "mrac_smc", "mrac", None]
    mrac, smc = got["controllers"]["mrac"], got["controllers"]["mrac_smc"]
    assert (mrac["designs"], mrac["certified"], mrac["certified_fraction"]) == (2, 2, 1.0)
    assert mrac["found_over_bound"]["worst"] == pytest.approx(0.5)
    assert (smc["designs"], smc["finished"], smc["certified"]) == (2, 1, 0)
    assert smc["uncertified"][0]["reason"] == "diverges"
    assert (
        got["certified_fraction"] == pytest.approx(2 / 4)
        and got["ratio"] == got["certified_fraction"]
    )


def test_the_benchmark_is_registered() -> None:
    assert BENCHMARKS["certified_plants"] == "workbench.bench.plants:certified_plants"


@pytest.mark.slow
def test_a_plant_point_is_searched_and_certified_above_what_the_search_found() -> None:
    """One point for real, on a short horizon (both loops on the full horizon: the slow tests
    of ``tests/worstcase/certify/adaptive/test_user_plant.py``)."""
    from workbench.study.model import load_study, with_overrides

    controller = CONTROLLERS[1]  # mrac_smc: the compensator's remainder and the c scan too

    study = with_overrides(load_study(), {"worstcase.horizon": 2.5, "worstcase.grid": 0.01})
    (params,) = plant_parameters(1, seed=7)
    rec: dict[str, Any] = plant_task((study, controller, params))
    assert rec["controller"] == controller and rec["parameters"] == params
    assert rec["certified"], rec["reason"]
    assert 0.0 < rec["found"] <= rec["bound"]
