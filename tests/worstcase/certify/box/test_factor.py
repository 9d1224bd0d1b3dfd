"""The box cover's factor c: the lowest largest floor over the box's centre and corners."""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path
from typing import Any

import pytest

import workbench
from workbench.study.model import load_study, with_overrides
from workbench.worstcase.certify.adaptive.windowed import search as windowed_search
from workbench.worstcase.certify.box import factor as box_factor_module
from workbench.worstcase.certify.box.factor import DEFAULT_C, FLOOR_WINDOWS, box_factor, box_plants
from workbench.worstcase.certify.box.subbox import AXES, SubBox, _centre_problem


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
        return max(windowed_search._floor_at(p, c, FLOOR_WINDOWS) for p in problems)

    assert largest(got["c"]) == got["largest_floor"]
    assert all(largest(c) >= got["largest_floor"] for c in windowed_search.FLOOR_COARSE)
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


def fake_certify(task: tuple[Any, ...]) -> dict[str, Any]:
    """Certifies a sub-box at most 0.1 wide in frequency, at any c."""
    ranges = task[1]
    lo, hi = ranges["omega_scale"]
    ok = hi - lo <= 0.1 + 1e-12
    return {
        "box": {a: list(map(float, ranges[a])) for a in AXES},
        "bound": 1.0 + hi if ok else None,
        "certified": ok,
        "reason": None if ok else "too wide",
        "gains": {},
        "wall_s": 0.0,
    }


def at_one_only(task: tuple[Any, ...]) -> dict[str, Any]:
    """:func:`fake_certify` at c = 1 only."""
    got = fake_certify(task)
    if float(task[3][-1]) != 1.0:
        return {**got, "certified": False, "bound": None, "reason": "diverges"}
    return got


def test_a_factor_whose_cover_does_not_close_falls_back_to_c_1(
    study: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Sub-box certificates stood in for: every cell closes at c = 1 and none at the factor's
    0.96. With the default budget the box is then covered at c = 1, and ``factor`` says which c
    was tried and why it was left; where the factor's cover closes, it is kept; below the
    default budget no second cover is run."""
    from workbench.worstcase.certify.box import branch_and_bound as bb

    chosen = {"c": 0.96, "largest_floor": 0.0103, "plants": 9, "chosen_by": "floors"}
    monkeypatch.setattr(bb, "box_factor", lambda *_args: dict(chosen))
    st = with_overrides(
        study,
        {
            "uncertainty.omega_scale": [0.8, 1.2],
            "uncertainty.zeta_scale": [0.99, 1.01],
            "uncertainty.kp_scale": [0.99, 1.01],
        },
    )
    opts = {"quiet": True, "workers": 1, "probe": False, "tighten": 0, "max_boxes": bb.MAX_BOXES}
    got = bb.box_bound(st, certify=at_one_only, **opts)
    assert got.certified and got.factor is not None
    assert got.factor["c"] == 1.0 and got.factor["tried"] == 0.96
    assert "did not close" in got.factor["chosen_by"]
    assert got.bound == bb.box_bound(st, certify=fake_certify, c_grid=(1.0,), **opts).bound
    kept = bb.box_bound(st, certify=fake_certify, **opts)  # closes at 0.96: no fallback
    assert kept.certified and kept.factor == chosen
    small = bb.box_bound(st, certify=at_one_only, **{**opts, "max_boxes": 8})  # below default
    assert not small.certified and small.factor == chosen  # no second cover
