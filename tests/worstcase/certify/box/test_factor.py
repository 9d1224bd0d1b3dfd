"""The box cover's factor c: the lowest largest floor over the box's centre and corners."""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path
from typing import Any

import pytest

import workbench
from workbench.study.model import load_study, with_overrides
from workbench.worstcase.certify.adaptive.windowed import floor as windowed_floor
from workbench.worstcase.certify.box import factor as box_factor_module
from workbench.worstcase.certify.box.cells import SubBox
from workbench.worstcase.certify.box.factor import DEFAULT_C, FLOOR_WINDOWS, box_factor, box_plants
from workbench.worstcase.certify.box.subbox import _centre_problem


@pytest.fixture(scope="module")
def study() -> Any:
    path = Path(workbench.__file__).parent / "studies" / "paper-redesign.toml"
    return with_overrides(load_study(path), {"worstcase.horizon": 5.0})


def test_the_plants_are_the_centre_and_each_corner_once() -> None:
    box = SubBox.of({"omega_scale": (0.8, 1.2), "zeta_scale": (0.9, 1.1), "kp_scale": (1, 1)})
    plants = box_plants(box)
    # kp has zero width: 4 corners, and the centre
    assert len(plants) == 5 and len(set(plants)) == 5
    assert plants[0] == SubBox.of({a: (v, v) for a, v in box.centre().items()})
    corners = {(b.omega_scale[0], b.zeta_scale[0], b.kp_scale[0]) for b in plants[1:]}
    f = Fraction
    want = {(f(w), f(z), f(1)) for w in (0.8, 1.2) for z in (0.9, 1.1)}
    assert corners == want and all(lo == hi for b in plants for lo, hi in b.ranges().values())


@pytest.mark.slow
def test_the_factor_has_the_lowest_largest_floor(study: Any) -> None:
    """The redesign's +-20 % box: the chosen c's largest floor over the nine plants, recomputed
    here plant by plant, is the reported one and no larger than at any coarse c (1 included,
    the factor the box used before), and lies strictly below the one at 1 (measured 0.96)."""
    whole = SubBox.of(study.uncertainty.model_dump())
    got = box_factor(study, whole, "mrac_smc")
    assert got["plants"] == 9 and got["largest_floor"] is not None
    problems = [_centre_problem(study, b, "mrac_smc")[0] for b in box_plants(whole)]

    def largest(c: float) -> float:
        return max(windowed_floor._floor_at(p, c, FLOOR_WINDOWS) for p in problems)

    assert largest(got["c"]) == got["largest_floor"]
    assert all(largest(c) >= got["largest_floor"] for c in windowed_floor.FLOOR_COARSE)
    assert got["largest_floor"] < largest(1.0)
    assert 0 < got["c"] < 1


def test_mrac_keeps_the_default_without_building_a_plant(
    study: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    def refuse(*_args: Any) -> Any:
        raise AssertionError("no plant is needed where c does not enter the loop")

    monkeypatch.setattr(box_factor_module, "_centre_problem", refuse)
    got = box_factor(study, SubBox.of(study.uncertainty.model_dump()), "mrac")
    assert got["c"] == DEFAULT_C and got["largest_floor"] is None
    assert "no compensator" in got["chosen_by"]
