"""A scenario's plants are simulated in alternating orders across the study's scenarios (two
scenario steps side by side then compile different loops first), and the result does not
depend on that order."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.sim import scenario
from workbench.study.model import load_study, with_overrides

STUDY = load_study()


def test_every_second_scenario_simulates_its_plants_in_reverse() -> None:
    names = list(STUDY.scenarios)
    assert len(names) >= 2
    order = ["design", "truth"]
    for i, name in enumerate(names):
        expected = order[::-1] if i % 2 else order
        assert scenario.simulation_order(STUDY, name, order) == expected
        assert scenario.simulation_order(STUDY, name, ("truth",)) == ["truth"]
    # a name the study does not list (nothing to alternate with) keeps the stored order
    assert scenario.simulation_order(STUDY, "not-a-scenario", order) == order


def test_the_result_is_the_same_in_either_simulation_order(monkeypatch: pytest.MonkeyPatch) -> None:
    name = list(STUDY.scenarios)[1]  # simulated in reverse
    short = with_overrides(
        STUDY, {f"scenarios.{name}.duration": 0.6, f"scenarios.{name}.control_on": 0.2}
    )
    assert scenario.simulation_order(short, name, ["design", "truth"]) == ["truth", "design"]
    kwargs = {"controllers": ("fixed", "mrac"), "plants": ("design", "truth")}
    reversed_run = scenario.run_scenario(short, name, **kwargs)
    monkeypatch.setattr(scenario, "simulation_order", lambda study, name, order: list(order))
    stored_run = scenario.run_scenario(short, name, **kwargs)
    assert reversed_run.data == stored_run.data
    assert list(reversed_run.arrays) == list(stored_run.arrays)
    for key, value in stored_run.arrays.items():
        assert np.array_equal(reversed_run.arrays[key], value), key
    # the scenario's own plant is still the one stored without a prefix
    first = reversed_run.data["plant"]
    assert first == short.scenario(name).plant
    other = "truth" if first == "design" else "design"
    assert f"{other}_y_mrac" in reversed_run.arrays and "y_mrac" in reversed_run.arrays
