"""Validated l1 norms against closed forms and the floating-point integral."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from workbench.worstcase.linear import bounds
from workbench.worstcase.validated.chunks import l1_chunks
from workbench.worstcase.validated.l1 import (
    balance,
    l1_upper,
    l1_upper_channels,
    reduce_structurally,
)


@pytest.mark.parametrize(("a", "T"), [(0.7, 5.0), (3.0, 0.2), (0.05, 20.0)])
def test_first_order_lag_brackets_closed_form(a: float, T: float) -> None:
    exact = (1 - math.exp(-a * T)) / a
    res = l1_upper(np.array([[-a]]), [1.0], [1.0], horizon=T)
    assert res.certified and res.upper is not None and res.lower is not None
    assert res.lower <= exact <= res.upper
    assert res.upper - res.lower <= 1e-12 * exact


def test_feedthrough_adds_its_magnitude() -> None:
    a, T = 2.0, 3.0
    res = l1_upper(np.array([[-a]]), [2.0], [1.5], -0.25, horizon=T)
    exact = 3.0 * (1 - math.exp(-a * T)) / a + 0.25
    assert res.lower is not None and res.upper is not None
    assert res.lower <= exact <= res.upper and res.upper == pytest.approx(exact, rel=1e-12)


@pytest.mark.parametrize("case", [(6.0, 0.05, 2.0, 0.5, 1.0), (10.0, 0.02, 1.0, 1.0, 3.0)])
def test_damped_oscillator_brackets_half_period_sum(case: tuple[float, ...], fake: Any) -> None:
    lin = bounds.linearise(fake.loop(*case))
    assert lin is not None
    for T in (0.7, 4.0):
        exact = fake.l1(*case, T=T)
        res = l1_upper(lin.A, lin.B, lin.C, lin.D, horizon=T)
        assert res.certified and res.upper is not None and res.lower is not None
        # the closed form is itself a float sum: allow its rounding
        assert res.lower <= exact * (1 + 1e-13) and exact <= res.upper * (1 + 1e-13)
        assert res.upper == pytest.approx(bounds.l1_continuous(lin, horizon=T), rel=1e-9)
        assert res.details["crossings"] == math.floor(T / (math.pi / fake.closed_form(*case)[1]))


def test_double_pole_needs_no_eigenvectors() -> None:
    # h(t) = t e^{-t} (a Jordan block): int_0^T = 1 - (1 + T) e^{-T}
    A = np.array([[-1.0, 1.0], [0.0, -1.0]])
    T = 6.0
    res = l1_upper(A, [0.0, 1.0], [1.0, 0.0], horizon=T)
    exact = 1 - (1 + T) * math.exp(-T)
    assert res.lower is not None and res.upper is not None
    assert res.lower <= exact <= res.upper and res.upper - res.lower < 1e-12


def test_reduction_and_balancing_keep_the_response() -> None:
    rng = np.random.default_rng(1)
    A = np.diag([-1.0, -2.0, -3.0, -0.5]) + np.triu(rng.normal(size=(4, 4)), 1) * 1e3
    A[3, :3] = 0.0
    A[:3, 3] = 0.0  # state 3 is isolated: neither reachable nor observable
    B, C = np.array([[0.0], [0.0], [1.0], [1.0]]), np.array([[1.0, 0.0, 0.0, 0.0]])
    Ar, Br, Cr = balance(*reduce_structurally(A, B, C))
    assert Ar.shape == (3, 3)
    for t in (0.1, 1.0, 3.0):
        full = (C @ bounds.sla.expm(A * t) @ B).item()
        assert (Cr @ bounds.sla.expm(Ar * t) @ Br).item() == pytest.approx(full, rel=1e-10)


def test_unstable_loop_still_bounded_over_finite_horizon() -> None:
    a, T = 0.5, 4.0
    res = l1_upper(np.array([[a]]), [1.0], [1.0], horizon=T)
    exact = (math.exp(a * T) - 1) / a
    assert res.lower is not None and res.upper is not None
    assert res.lower <= exact <= res.upper


def test_bad_data_is_not_certified() -> None:
    res = l1_upper(np.array([[np.nan]]), [1.0], [1.0], horizon=1.0)
    assert not res.certified and res.upper is None and "non-finite" in (res.reason or "")
    assert l1_upper(np.array([[-1.0]]), [1.0], [1.0], horizon=0.0).reason is not None


def test_channels_are_the_single_norms() -> None:
    A = np.array([[-1.0, 0.0], [0.0, -2.0]])
    res = l1_upper_channels(A, np.eye(2), np.eye(2), horizon=1.0)
    assert res[0][1].upper == 0.0 and res[1][0].upper == 0.0
    assert res[1][1].upper == pytest.approx((1 - math.exp(-2.0)) / 2, rel=1e-12)


def test_paper_fixed_loop_agrees_with_float_integral() -> None:
    from workbench.control.loop import build_closed_loop
    from workbench.plant.from_study import plant_for
    from workbench.study.model import load_study

    study = load_study()
    loop = build_closed_loop(study, controller="fixed", plant=plant_for(study, "design"))
    lin = bounds.linearise(loop)
    assert lin is not None
    res = l1_upper(lin.A, lin.B, lin.C, lin.D, horizon=20.0)
    assert res.certified and res.upper is not None and res.lower is not None
    assert res.upper - res.lower < 1e-12 * res.upper
    assert res.upper == pytest.approx(bounds.l1_continuous(lin, horizon=20.0), rel=1e-9)


def test_flow_encloses_the_closed_form_rotation() -> None:
    # e^{At} B for A = [[-a, w], [-w, -a]], B = (1, 0): e^{-at} (cos wt, -sin wt), in arb
    from flint import arb, arb_mat

    from workbench.worstcase.validated.enclosures import Flow, inf_norm, working_precision

    a, w, T = 0.3, 7.0, 20.0
    with working_precision(96):
        M = arb_mat([[-a, w], [-w, -a]])
        flow = Flow(M, arb_mat([[1.0], [0.0]]), inf_norm(M), T)
        rng = np.random.default_rng(3)
        times = [0.0, T, T * (1 - 2**-40), 1e-12, *rng.uniform(0, T, 200), 1.5 * T]
        for t in times:
            z = flow.at(float(t))
            decay = (-arb(a) * arb(t)).exp()
            exact = (decay * (arb(w) * arb(t)).cos(), -decay * (arb(w) * arb(t)).sin())
            for i in range(2):
                assert z[i, 0].overlaps(exact[i])  # the exact point lies in the ball
                assert float(z[i, 0].rad()) < 1e-24  # and the ball is tight
        assert flow.at(3.25) is flow.at(3.25)  # cached per point


def test_primitive_encloses_the_first_order_integral() -> None:
    from flint import arb

    from workbench.worstcase.validated.enclosures import Response, working_precision

    a, T = 1.7, 5.0
    with working_precision(96):
        resp = Response(np.array([[-a]]), np.array([[2.0]]), np.array([[0.5]]), T)
        for t in (0.0, 0.1, 1.0, 2.2, T):
            exact = (1 - (-arb(a) * arb(t)).exp()) / arb(a)  # int_0^t e^{-a s} ds, times 1
            got = resp.primitive(t)
            assert got.overlaps(exact) and float(got.rad()) < 1e-25
            assert resp.value(t).overlaps((-arb(a) * arb(t)).exp())


def test_repeated_norm_is_answered_from_the_memo_as_a_copy() -> None:
    from workbench.worstcase.validated import l1 as validated

    A = np.array([[-0.4, 3.0], [-3.0, -0.4]])
    first = l1_upper(A, [1.0, 0.0], [1.0, 0.0], horizon=7.0)
    size = len(validated._MEMO)
    again = l1_upper(A.copy(), np.array([1.0, 0.0]), [1.0, 0.0], horizon=7.0)
    assert len(validated._MEMO) == size and again == first and again.details is not first.details
    other = l1_upper(A, [1.0, 0.0], [1.0, 0.0], horizon=7.5)  # another horizon: computed anew
    assert other.upper is not None and first.upper is not None and other.upper > first.upper


def test_negligible_pieces_stay_unsigned_and_count_whole() -> None:
    """A stretch where |h| is below the enclosures' radius: with a negligible size above its
    whole contribution it is one unsigned piece; with none it is cut to the work limit."""
    from flint import arb

    from workbench.worstcase.validated.l1 import _pieces

    class Tail:  # h is a ball around 0 of radius 1e-30 everywhere: no sign can be proven
        def enclose(self, a: float, b: float, order: int = 0) -> Any:
            return arb(0, 1e-30)

        def value(self, t: float) -> Any:
            return arb(0, 1e-30)

    one = _pieces(Tail(), 19.0, 20.0, 1e-12, [10_000], negligible=1e-29)  # type: ignore[arg-type]
    assert len(one) == 1 and one[0][:3] == (19.0, 20.0, 0)
    cut = _pieces(Tail(), 19.0, 20.0, 1e-12, [10_000], negligible=0.0)  # type: ignore[arg-type]
    assert len(cut) > 1000 and all(p[2] == 0 for p in cut)


def test_negligible_size_scales_with_the_response_and_leaves_the_bound_tight() -> None:
    """The size is NEGLIGIBLE * T * max|h| (max|h| of a first-order lag is h(0) = c b), and
    on a lightly damped oscillator long past its decay the bound keeps its closed form."""
    from workbench.worstcase.validated.l1 import NEGLIGIBLE, negligible_size

    got = negligible_size(np.array([[-2.0]]), np.array([3.0]), np.array([0.5]), 4.0)
    assert got == pytest.approx(NEGLIGIBLE * 4.0 * 1.5, rel=1e-12)
    a, w, T = 2.0, 10.0, 20.0  # h = e^{-a t} sin(w t): e^{-40} of its size by T
    A = np.array([[0.0, 1.0], [-(a * a + w * w), -2 * a]])
    res = l1_upper(A, [0.0, w], [1.0, 0.0], horizon=T)
    half = w * (1 + math.exp(-a * math.pi / w)) / (a * a + w * w)  # one half period's integral
    q = math.exp(-a * math.pi / w)
    exact = half / (1 - q)  # every half period to infinity; the rest past T is below 1e-17
    assert res.certified and res.upper is not None
    assert res.upper == pytest.approx(exact, rel=1e-9) and res.upper >= exact * (1 - 1e-15)


@pytest.mark.parametrize(("a", "T", "W"), [(0.7, 5.0, 4), (0.3, 2.0, 3)])
def test_chunks_of_a_first_order_lag_bracket_the_closed_form(a: float, T: float, W: int) -> None:
    """Each chunk is above its exact integral (e^{-a t_m} - e^{-a t_{m+1}}) / a, also at
    window ends no float represents (T / 3), and not far above it; the first carries |D|."""
    from fractions import Fraction

    got = l1_chunks(np.array([[-a]]), [1.0], [1.0], 0.5, horizon=T, windows=W)
    assert not isinstance(got, str) and len(got) == W
    for m, chunk in enumerate(got):
        lo, hi = float(Fraction(T) * m / W), float(Fraction(T) * (m + 1) / W)
        exact = (math.exp(-a * lo) - math.exp(-a * hi)) / a + (0.5 if m == 0 else 0.0)
        assert exact * (1 - 1e-13) <= chunk <= exact * (1 + 1e-9)


@pytest.mark.parametrize("case", [(6.0, 0.05, 2.0, 0.5, 1.0), (10.0, 0.02, 1.0, 1.0, 3.0)])
def test_chunks_of_an_oscillator_agree_with_the_norms_on_each_prefix(
    case: tuple[float, ...], fake: Any
) -> None:
    """Chunks cut through signed runs: each lies between the differences of the validated
    norms on the prefixes [0, t_m] (a second method: one partition per prefix)."""
    lin = bounds.linearise(fake.loop(*case))
    assert lin is not None
    T, W = 4.0, 5
    got = l1_chunks(lin.A, lin.B, lin.C, lin.D, horizon=T, windows=W)
    assert not isinstance(got, str)
    pre = [l1_upper(lin.A, lin.B, lin.C, lin.D, horizon=T * j / W) for j in range(1, W + 1)]
    assert all(p.upper is not None and p.lower is not None for p in pre)
    for m, chunk in enumerate(got):
        upper = pre[m].upper - (pre[m - 1].lower if m else 0.0)  # type: ignore[operator]
        lower = pre[m].lower - (pre[m - 1].upper if m else 0.0)  # type: ignore[operator]
        assert lower * (1 - 1e-12) - 1e-15 <= chunk <= upper * (1 + 1e-12) + 1e-15
    assert sum(got) >= pre[-1].lower  # type: ignore[operator]


def test_chunks_refuse_bad_data() -> None:
    assert isinstance(l1_chunks(np.array([[-1.0]]), [1.0], [1.0], horizon=0.0, windows=2), str)
    assert isinstance(l1_chunks(np.array([[np.nan]]), [1.0], [1.0], horizon=1.0, windows=2), str)
