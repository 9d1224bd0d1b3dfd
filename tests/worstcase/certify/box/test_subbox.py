"""The certified bound over a box of plants: exact perturbation gains, an exact tiling check,
the branch-and-bound bookkeeping, and one real sub-box certificate that lies above the worst
cases found at the box's corners."""

from __future__ import annotations

import functools
import itertools
import math
import random
from fractions import Fraction
from typing import Any

import numpy as np
import pytest

from workbench.control.loop import build_closed_loop
from workbench.design.evaluate import worst_case
from workbench.plant.from_study import plant_for
from workbench.study.model import load_study, with_overrides
from workbench.verify.regions import perturbed
from workbench.worstcase.certify.adaptive.model import _parts
from workbench.worstcase.certify.box.branch_and_bound import box_bound
from workbench.worstcase.certify.box.cells import AXES, SubBox, split_axis, tiles
from workbench.worstcase.certify.box.subbox import (
    _centre_problem,
    certify_sub_box,
    family_base,
    perturbation_of,
    rechecked_proposal,
    screen_sub_box,
)
from workbench.worstcase.certify.certificate import Failed


@pytest.fixture(scope="module")
def study() -> Any:
    from pathlib import Path

    import workbench

    path = Path(workbench.__file__).parent / "studies" / "paper-redesign.toml"
    return with_overrides(load_study(path), {"worstcase.horizon": 5.0})


def _box(h: float, hz: float | None = None) -> SubBox:
    hz = h if hz is None else hz
    return SubBox.of(
        {"omega_scale": (1 - h, 1 + h), "zeta_scale": (1 - hz, 1 + hz), "kp_scale": (1 - h, 1 + h)}
    )


def test_perturbation_gains_bound_every_plant_and_are_attained(study: Any) -> None:
    base = perturbed(plant_for(study, "design"), 1.0, 1.0, 1.0)
    box = SubBox.of({"omega_scale": (0.9, 1.05), "zeta_scale": (0.8, 1.2), "kp_scale": (1.1, 1.2)})
    sc = box.centre()
    centre = perturbed(base, sc["omega_scale"], sc["zeta_scale"], sc["kp_scale"])
    setup = build_closed_loop(study, controller="mrac_smc", plant=centre).setup["plant"]
    pert = perturbation_of(base, setup, box)
    wn, zn, bn, _ = family_base(base)
    a1, a2 = -Fraction(setup["A"][1][0]), -Fraction(setup["A"][1][1])
    bc = Fraction(setup["B_u"][1][0])

    def gaps(sw: Fraction, sz: Fraction, sk: Fraction) -> tuple[Fraction, ...]:
        w, z, b = wn * sw, zn * sz, bn * sk
        return abs(w * w - a1), abs(2 * z * w - a2), abs(b - bc)

    rng = random.Random(1)
    bounds = (*pert.state_gains, pert.input_gain)
    for _ in range(200):  # exact rational plants anywhere in the box
        s = [
            lo + (hi - lo) * Fraction(rng.randint(0, 10**6), 10**6)
            for lo, hi in box.ranges().values()
        ]
        assert all(g <= b for g, b in zip(gaps(*s), bounds, strict=True))
    corners = [gaps(*c) for c in itertools.product(*box.ranges().values())]
    for k in range(3):  # tight: each bound is the value at a corner
        assert max(c[k] for c in corners) == bounds[k]
    # the centre plant is a member of the family to rounding of its floats
    assert abs(float(a1) - float((wn * Fraction(sc["omega_scale"])) ** 2)) < 1e-12 * float(a1)


def test_tiles_is_exact() -> None:
    whole = _box(0.2)
    left, right = whole.split("omega_scale")
    a, b = right.split("kp_scale")
    assert tiles([left, a, b], whole)
    assert not tiles([left, a], whole)  # a hole
    assert not tiles([left, a, b, b], whole)  # an overlap (volumes add to more)
    shifted = SubBox(
        omega_scale=(left.omega_scale[0], right.omega_scale[0] + Fraction(1, 100)),
        zeta_scale=left.zeta_scale,
        kp_scale=left.kp_scale,
    )
    assert not tiles([shifted, a, b], whole)  # overlapping interiors, a sliver left out


def test_tiles_checks_the_axes_with_width_when_one_has_none() -> None:
    """A box with lo == hi on one axis: zero volumes must not make every cover pass."""
    flat = SubBox(
        omega_scale=(Fraction(4, 5), Fraction(6, 5)),
        zeta_scale=(Fraction(1), Fraction(1)),
        kp_scale=(Fraction(4, 5), Fraction(6, 5)),
    )
    left, right = flat.split("omega_scale")
    a, b = right.split("kp_scale")
    assert tiles([left, a, b], flat)
    assert not tiles([left, a], flat)  # a hole, of zero 3-d volume
    assert not tiles([left, a, b, b], flat)  # an overlap
    assert not tiles([], flat)
    point = SubBox(*(((Fraction(1), Fraction(1)),) * 3))
    assert tiles([point], point) and not tiles([], point)


def fake_certify(task: tuple[Any, dict[str, Any], str, tuple[float, ...]]) -> dict[str, Any]:
    """Certifies a sub-box only when its frequency range is at most 0.1 wide."""
    _study, ranges, _controller, _c, *_pieces = task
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


def test_branch_and_bound_bookkeeping(study: Any) -> None:
    st = with_overrides(
        study,
        {
            "uncertainty.omega_scale": [0.8, 1.2],
            "uncertainty.zeta_scale": [0.99, 1.01],
            "uncertainty.kp_scale": [0.99, 1.01],
        },
    )
    opts = {"certify": fake_certify, "quiet": True, "workers": 1, "probe": False, "tighten": 0}
    opts["c_grid"] = (1.0,)  # given: the factor's floors are not what this counts
    got = box_bound(st, max_boxes=50, **opts)
    # omega is split first (weight 3) until 0.1 wide: 4 leaves, 1 + 2 failed parents
    assert got.certified and got.covered_fraction == 1.0
    assert len(got.leaves) == 4 and got.certificates == 7
    assert got.bound == pytest.approx(2.2, abs=1e-12)
    assert got.worst_box["omega_scale"] == [1.1, 1.2]
    short = box_bound(st, max_boxes=5, **opts)
    assert not short.certified and short.bound is None
    assert short.covered_fraction == pytest.approx(0.5, abs=1e-12)
    assert "budget 5" in short.reason and "0.500" in short.reason


def fake_sized(task: tuple[Any, ...]) -> dict[str, Any]:
    """Certifies a sub-box at most 0.1 wide in frequency, with bound 1 + centre + width."""
    got = fake_certify(task)
    lo, hi = task[1]["omega_scale"]
    if got["certified"]:
        got["bound"] = 1.0 + (lo + hi) / 2 + (hi - lo)
    return got


def test_tightening_splits_the_worst_leaves_and_keeps_a_cover(
    study: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Two rounds of two splits (8 certificates) after the 7 of the cover: by hand, the worst
    leaf goes 2.25 -> 2.225 -> 2.2125, and the 8 leaves still tile the box exactly."""
    from workbench.worstcase.certify.box import tighten

    monkeypatch.setattr(tighten, "PARENTS", 2)
    st = with_overrides(
        study,
        {
            "uncertainty.omega_scale": [0.8, 1.2],
            "uncertainty.zeta_scale": [0.99, 1.01],
            "uncertainty.kp_scale": [0.99, 1.01],
        },
    )
    opts = {"certify": fake_sized, "quiet": True, "workers": 1, "probe": False, "tighten": 8}
    opts["c_grid"] = (1.0,)  # given: the factor's floors are not what this counts
    got = box_bound(st, max_boxes=50, **opts)
    assert got.certified and got.cover_bound == pytest.approx(2.25, abs=1e-12)
    assert got.tightening_certificates == 8 and got.certificates == 15
    assert got.bound == pytest.approx(2.2125, abs=1e-12)
    assert got.worst_box["omega_scale"] == pytest.approx([1.175, 1.2], abs=1e-12)
    whole = SubBox.of(st.uncertainty.model_dump())
    assert len(got.leaves) == 8 and tiles([SubBox.of(r["box"]) for r in got.leaves], whole)
    capped = box_bound(st, max_boxes=9, **opts)
    assert capped.tightening_certificates == 2  # the budget left after the cover
    assert capped.bound == pytest.approx(2.225, abs=1e-12)


def fake_screen(task: tuple[Any, ...]) -> dict[str, Any]:
    """The float screen of :func:`fake_sized`: the same bound, not certified."""
    got = fake_sized(task)
    return {**got, "certified": False, "screened": True, "start": [0.5]}


def failing_above(limit: float, task: tuple[Any, ...]) -> dict[str, Any]:
    """A fake certificate that fails on every sub-box whose frequency reaches above *limit*."""
    got = fake_sized(task)
    assert task[5] == [0.5]  # the screen's warm start is handed to the certificate
    if task[1]["omega_scale"][1] > limit + 1e-12:
        return {**got, "bound": None, "certified": False, "reason": "does not close"}
    return got


def test_screened_tightening_certifies_what_it_keeps_or_keeps_the_cover() -> None:
    """The halves are screened and only the kept ones certified; where a kept half does not
    certify, the cover's own certified leaf of that region comes back, so the leaves still tile
    the box and every one of them is certified."""
    from workbench.worstcase.certify.box.tighten import tighten_worst

    whole = SubBox.of(
        {"omega_scale": (0.8, 1.2), "zeta_scale": (0.99, 1.01), "kp_scale": (0.99, 1.01)}
    )
    cover = [fake_sized((None, b.to_dict(), "mrac_smc", (1.0,))) for b in _quarters(whole)]
    run = {"executor": "local", "workers": 1, "quiet": True}
    for limit, want in [(1.2, 2.225), (1.175, 2.25)]:  # one round of 4 splits
        spent, leaves = tighten_worst(
            None,
            cover,
            "mrac_smc",
            (1.0,),
            False,
            8,
            functools.partial(failing_above, limit),
            run,
            screen=fake_screen,
        )
        assert spent == 8
        assert all(r["certified"] for r in leaves)
        assert tiles([SubBox.of(r["box"]) for r in leaves], whole)
        assert max(r["bound"] for r in leaves) == pytest.approx(want, abs=1e-12)
    # limit 1.175: the kept halves of [1.1, 1.2] reach 1.2 and fail: that cover leaf is back
    assert any(r["box"]["omega_scale"] == [1.1, 1.2] for r in leaves)


def test_the_tightening_stops_at_the_target_once_its_first_halves_are_spent() -> None:
    """With a target the rounds end as soon as the worst leaf is at most the target, but not
    before the *first* halves: by hand (bound 1 + centre + width, four rounds of 8 halves
    available), the worst leaf goes 2.25 -> 2.225 after one round, which meets a target of
    2.23, so with first = 0 (or 8) one round is spent and with first = 16 a second one too
    (2.2125); without a target all four rounds are."""
    from workbench.worstcase.certify.box.tighten import tighten_worst

    whole = SubBox.of(
        {"omega_scale": (0.8, 1.2), "zeta_scale": (0.99, 1.01), "kp_scale": (0.99, 1.01)}
    )
    cover = [fake_sized((None, b.to_dict(), "mrac_smc", (1.0,))) for b in _quarters(whole)]
    run = {"executor": "local", "workers": 1, "quiet": True}

    def tighten(**opts: Any) -> tuple[int, float]:
        spent, leaves = tighten_worst(
            None, cover, "mrac_smc", (1.0,), False, 32, fake_sized, run, screen=fake_screen,
            **opts,
        )  # fmt: skip
        assert all(r["certified"] for r in leaves)
        assert tiles([SubBox.of(r["box"]) for r in leaves], whole)
        return spent, max(r["bound"] for r in leaves)

    spent, worst = tighten(target=2.23)
    assert spent == 8 and worst == pytest.approx(2.225, abs=1e-12)
    assert tighten(target=2.23, first=8) == (spent, worst)
    spent, worst = tighten(target=2.23, first=16)
    assert spent == 16 and worst == pytest.approx(2.2125, abs=1e-12)
    spent, worst = tighten()
    assert spent == 32 and worst < 2.2125


def test_screened_leaves_are_certified_or_halved_and_still_tile() -> None:
    """The final batch of a screened cover: every leaf certified from its proposal; a leaf that
    does not certify is halved and its halves certified, so the leaves tile the box, all of
    them certified, and the certificates of the halves are counted."""
    from workbench.runtime.executors import run_tasks
    from workbench.worstcase.certify.box.branch_and_bound import certify_leaves

    whole = SubBox.of(
        {"omega_scale": (0.8, 1.2), "zeta_scale": (0.99, 1.01), "kp_scale": (0.99, 1.01)}
    )
    screens = [fake_screen((None, b.to_dict(), "mrac_smc", (1.0,))) for b in _quarters(whole)]
    run = {"executor": "local", "workers": 1, "quiet": True}
    fails_wide = functools.partial(failing_wider, 0.06)  # the 0.1-wide quarters fail
    leaves, failed, pending, rechecked, spent = certify_leaves(
        None, screens, "mrac_smc", (1.0,), False, 8, run_tasks, run, fails_wide
    )
    assert rechecked == 4 and spent == 8 and len(failed) == 4 and not pending
    assert len(leaves) == 8 and all(r["certified"] for r in leaves)
    assert tiles([SubBox.of(r["box"]) for r in leaves], whole)
    short = certify_leaves(None, screens, "mrac_smc", (1.0,), False, 5, run_tasks, run, fails_wide)
    assert len(short[2]) == 3 and short[4] == 5  # three halves left: the box is not covered


def test_splits_below_the_largest_leaf_are_undone_and_redone_when_that_is_worse() -> None:
    """By hand: the quarters' bounds are 1.95, 2.05, 2.15, 2.25 (1 + centre + width), the worst
    and the best are split (halves 2.175, 2.225 and 1.875, 1.925). The box's bound is 2.225, so
    the split of the best quarter (1.95) bought nothing and is undone; if that quarter's own
    certificate then came out above 2.225, its halves are certified instead."""
    from workbench.runtime.executors import run_tasks
    from workbench.worstcase.certify.box.branch_and_bound import certify_leaves
    from workbench.worstcase.certify.box.tighten import coarsened

    whole = SubBox.of(
        {"omega_scale": (0.8, 1.2), "zeta_scale": (0.99, 1.01), "kp_scale": (0.99, 1.01)}
    )
    quarters = [fake_screen((None, b.to_dict(), "mrac_smc", (1.0,))) for b in _quarters(whole)]
    above: dict[int, dict[str, Any]] = {}
    leaves = quarters[1:3]
    for q in (quarters[0], quarters[3]):
        for h in SubBox.of(q["box"]).split("omega_scale"):
            half = fake_screen((None, h.to_dict(), "mrac_smc", (1.0,)))
            above[id(half)] = q
            leaves.append(half)
    got = coarsened(leaves, above)
    assert len(got) == 5 and tiles([SubBox.of(r["box"]) for r in got], whole)
    (back,) = [r for r in got if "refines" in r]
    assert back["box"]["omega_scale"] == [0.8, 0.9] and len(back["refines"]) == 2
    assert max(r["bound"] for r in got) == pytest.approx(2.225, abs=1e-12)
    run = {"executor": "local", "workers": 1, "quiet": True}
    for certify, count, rechecked in [(fake_sized, 5, 5), (worse_low_quarter, 6, 7)]:
        out, failed, pending, n, spent = certify_leaves(
            None, got, "mrac_smc", (1.0,), False, 8, run_tasks, run, certify
        )
        assert len(out) == count and n == rechecked and not failed and not pending
        assert spent == 0 and all(r["certified"] for r in out)
        assert tiles([SubBox.of(r["box"]) for r in out], whole)
        assert max(r["bound"] for r in out) == pytest.approx(2.225, abs=1e-12)


def worse_low_quarter(task: tuple[Any, ...]) -> dict[str, Any]:
    """:func:`fake_sized`, with the quarter [0.8, 0.9] certified at 3 (above every other leaf)."""
    got = fake_sized(task)
    if task[1]["omega_scale"] == [0.8, 0.9]:
        return {**got, "bound": 3.0}
    return got


def failing_wider(width: float, task: tuple[Any, ...]) -> dict[str, Any]:
    """:func:`fake_sized`, failing on every sub-box wider than *width* in frequency."""
    got = fake_sized(task)
    lo, hi = task[1]["omega_scale"]
    if hi - lo > width:
        return {**got, "bound": None, "certified": False, "reason": "does not close"}
    return got


def _quarters(box: SubBox) -> list[SubBox]:
    a, b = box.split("omega_scale")
    return [*a.split("omega_scale"), *b.split("omega_scale")]


def test_split_axis_follows_the_shares_and_never_a_flat_axis() -> None:
    box = SubBox.of({"omega_scale": (0.9, 1.0), "zeta_scale": (0.8, 1.2), "kp_scale": (0.8, 1)})
    assert split_axis(box) == "kp_scale"  # by the weights: relative width times SPLIT_WEIGHT
    shares = {"omega_scale": 3.0, "zeta_scale": 0.1, "kp_scale": 2.0}
    assert split_axis(box, shares) == "omega_scale"
    assert split_axis(box, {**shares, "zeta_scale": 5.0}) == "zeta_scale"
    flat = SubBox.of({"omega_scale": (1, 1), "zeta_scale": (0.8, 1.2), "kp_scale": (1, 1.1)})
    assert split_axis(flat, shares) == "kp_scale"  # the largest share has no width
    assert split_axis(box, {}) == split_axis(box, None) == "kp_scale"
    assert split_axis(box, {**shares, "kp_scale": math.nan}) == "kp_scale"  # no usable shares


def test_warm_certificate_is_rechecked_and_lies_above_the_corners(study: Any) -> None:
    """A half certified from its neighbour's fixed-point weights: the warm search gave it (its
    validated re-check passed), it lies above every peak found at its corners and within 2 %
    of the full search's certificate of the same half (measured: 1 % looser, the multipliers
    solved once at the neighbour's weights instead of re-solved at its own fixed point)."""
    left = {"omega_scale": [0.98, 1.0], "zeta_scale": [0.99, 1.01], "kp_scale": [0.99, 1.01]}
    right = {**left, "omega_scale": [1.0, 1.02]}
    first = certify_sub_box((study, left, "mrac_smc", (1.0,), False))
    assert first["certified"] and not first["warm"] and first["weights"] is not None
    assert set(first["contributions"]) == set(AXES)
    warm = certify_sub_box((study, right, "mrac_smc", (1.0,), False, first["weights"]))
    cold = certify_sub_box((study, right, "mrac_smc", (1.0,), False))
    assert warm["certified"] and warm["warm"] and warm["start"] == first["weights"]
    assert cold["certified"] and not cold["warm"]
    assert warm["bound"] == pytest.approx(cold["bound"], rel=2e-2)
    base = perturbed(plant_for(study, "design"), 1.0, 1.0, 1.0)
    for s in itertools.product(*right.values()):
        found = worst_case(study, budget=1, plant=perturbed(base, *s))["found"]
        assert 0 < found <= warm["bound"]
    screened = screen_sub_box((study, right, "mrac_smc", (1.0,), False, first["weights"]))
    assert not screened["certified"] and screened["bound"] is not None
    assert screened["bound"] == pytest.approx(warm["bound"], rel=1e-6)  # proposed, then proven
    # the screen's proposal, re-checked without searching again: the warm certificate itself
    task = (study, right, "mrac_smc", (1.0,), False, first["weights"], screened["candidate"])
    proven = certify_sub_box(task)
    assert proven["certified"] and proven["warm"]
    assert screened["bound"] <= proven["bound"] == pytest.approx(warm["bound"], rel=1e-12)
    problem, pert = _centre_problem(study, SubBox.of(right), "mrac_smc")
    assert rechecked_proposal(problem, pert, screened["candidate"]).certified
    for scale in (0.5, 0.99):  # a claimed point below the least fixed point is refused
        arrays = screened["candidate"]["arrays"]
        lower = [v * scale for v in arrays["claimed"]]
        forged = {**screened["candidate"], "arrays": {**arrays, "claimed": lower}}
        assert rechecked_proposal(problem, pert, forged) is None
        again = certify_sub_box((*task[:6], forged))  # ... and the searches certify it instead
        assert again["certified"] and again["bound"] == pytest.approx(warm["bound"], rel=1e-12)
    wider = {**right, "kp_scale": [0.9, 1.1]}  # the proposal of one box proves nothing of another
    problem, pert = _centre_problem(study, SubBox.of(wider), "mrac_smc")
    assert rechecked_proposal(problem, pert, screened["candidate"]) is None


def test_plant_input_decomposition_matches_the_loop(study: Any) -> None:
    """u = (u0 - k s) + v + (u_s + k s): the rows the perturbation bound uses are the loop's."""
    loop = build_closed_loop(study, controller="mrac_smc", plant=plant_for(study, "design"))
    parts = _parts(loop)
    assert not isinstance(parts, Failed)
    f = {k: np.vectorize(float)(getattr(parts, k)) for k in ("up0", "Cw", "Cy", "Cphi", "Cs")}
    ctrl = loop.setup["controller"]
    gamma, theta0 = np.asarray(ctrl["gamma"], float), np.asarray(ctrl["theta0"], float)
    eta, a = float(ctrl["smc"]["eta"]), float(ctrl["smc"]["a"])
    rng = np.random.default_rng(3)
    th = loop.theta_slice()
    for _ in range(5):
        z = rng.normal(size=len(parts.labels)) * 1e-2
        theta = theta0 + rng.normal(size=theta0.size)
        x = np.zeros(loop.n_states)
        x[list(parts.loop_index)] = z
        x[th] = theta
        u = float(loop.rhs(x=x, d=0.3, r=0.0, on=1.0)["u"])
        y, phi = float(f["Cy"] @ z), f["Cphi"] @ z
        v = (theta - theta0) @ (f["Cw"] @ z) - int(ctrl["sign_rho"]) * float(
            phi @ (gamma * phi)
        ) * y
        u_s = -eta * np.tanh(a * float(f["Cs"] @ z))
        assert u == pytest.approx(float(f["up0"] @ z) + v + u_s, rel=1e-12, abs=1e-15)


def test_sub_box_certificate_lies_above_the_corners(study: Any) -> None:
    h = 0.01
    st = with_overrides(
        study,
        {f"uncertainty.{a}": [1 - h, 1 + h] for a in AXES},
    )
    got = box_bound(st, max_boxes=1, quiet=True, workers=1)
    assert got.certified, got.reason
    assert got.certificates == 1 and len(got.leaves) == 1
    assert got.factor is not None and got.factor["largest_floor"] is not None  # c chosen
    bound = got.bound
    base = perturbed(plant_for(st, "design"), 1.0, 1.0, 1.0)
    found = []
    for s in itertools.product(*[(1 - h, 1 + h)] * 3):
        plant = perturbed(base, *s)
        found.append(worst_case(st, budget=1, plant=plant)["found"])
    assert max(found) <= bound
    assert max(found) / bound > 0.6  # and not vacuous: the sign signal reaches most of it


def test_initial_depth_is_the_smallest_that_closes(monkeypatch: pytest.MonkeyPatch) -> None:
    import workbench.worstcase.certify.box.subbox as boxes

    seen: list[float] = []

    def closes(_study: Any, box: SubBox, _controller: str, _c: float) -> tuple[float] | None:
        lo, hi = box.omega_scale
        seen.append(float(hi - lo))
        assert float(lo + hi) / 2 == pytest.approx(1.0)  # probes are centred on the box
        return (float(hi - lo),) if hi - lo <= Fraction(1, 10) + Fraction(1, 10**12) else None

    monkeypatch.setattr(boxes, "float_weights", closes)
    whole = SubBox.of(
        {"omega_scale": (0.8, 1.2), "zeta_scale": (0.99, 1.01), "kp_scale": (0.99, 1.01)}
    )
    depth, probes = boxes.initial_depth(None, whole, "mrac_smc", 1.0, max_depth=6)
    assert depth == 2 and len(probes) == len(seen) == 3  # bisection over 0..6: 3, 1, 2
    assert [p["depth"] for p in probes] == [3, 1, 2]
    weights = [p["weights"] for p in probes]  # the warm starts of the cells of their sizes
    assert weights[1] is None and weights[0] == pytest.approx([0.05], abs=1e-12)
    assert weights[2] == pytest.approx([0.1], abs=1e-12)
    # a budget for finer cells: the smallest depth that closes is 2, the cells are cut to 4
    # (one more probe, of that size) where those close too
    seen.clear()
    depth, probes = boxes.initial_depth(None, whole, "mrac_smc", 1.0, max_depth=6, at_least=4)
    assert depth == 4 and [p["depth"] for p in probes] == [3, 1, 2, 4] and len(seen) == 4
    assert probes[-1]["closes"] and probes[-1]["weights"] == pytest.approx([0.025], abs=1e-12)
    depth, probes = boxes.initial_depth(None, whole, "mrac_smc", 1.0, max_depth=6, at_least=3)
    assert depth == 3 and len(probes) == 3  # the bisection's own probe of depth 3 is reused
    assert boxes.initial_depth(None, whole, "mrac_smc", 1.0, max_depth=6, at_least=1)[0] == 2

    def only_the_middle(_study: Any, box: SubBox, _controller: str, _c: float) -> Any:
        lo, hi = box.omega_scale  # closes at widths 0.1 and 0.05 alone, not at 0.025
        return (1.0,) if 0.04 <= float(hi - lo) <= 0.11 else None

    monkeypatch.setattr(boxes, "float_weights", only_the_middle)
    depth, probes = boxes.initial_depth(None, whole, "mrac_smc", 1.0, max_depth=6, at_least=4)
    assert depth == 2 and not probes[-1]["closes"]


def test_pieces_help_compares_the_two_storages(monkeypatch: pytest.MonkeyPatch) -> None:
    """The piecewise storage is kept for the cells only when it lowers the float peak by 1e-4
    relative or more, or when the affine storage alone gives no peak to compare with."""
    import workbench.worstcase.certify.adaptive.search as adaptive
    import workbench.worstcase.certify.box.subbox as boxes

    peaks: dict[int, float | None] = {}

    def fake_search(*_a: Any, **_k: Any) -> tuple[list[Any], list[dict[str, Any]], list[str]]:
        return [], [{"segments": k, "peak": v} for k, v in peaks.items()], []

    monkeypatch.setattr(adaptive, "float_search", fake_search)
    monkeypatch.setattr(boxes, "_centre_problem", lambda *_a: (None, None))
    box = _box(0.01)
    for one, five, want in [(1.0, 0.99, True), (1.0, 0.99995, False), (1.0, 1.0, False)]:
        peaks = {1: one, 5: five}
        assert boxes.pieces_help(None, box, "mrac_smc", 1.0) is want
    peaks = {1: None, 5: 0.5}  # only the piecewise storage closed
    assert boxes.pieces_help(None, box, "mrac_smc", 1.0) is True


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
