"""The work shared across the channels of one model (flows, exponentials, partitions, the float
side): every channel gets what it gets alone, and each still brackets an independent value."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.integrate as si
import scipy.linalg as sla
import scipy.optimize as so

from workbench.worstcase.validated import enclosures, modal
from workbench.worstcase.validated import l1 as validated
from workbench.worstcase.validated.chunks import l1_chunks
from workbench.worstcase.validated.l1 import forget_kept, l1_upper, l1_upper_channels

T = 6.0
# a lag x1 (-0.8) driving a damped oscillator (x2, x3; sigma 0.3, omega 4): the channels reduce
# to different state sets (x1 alone, the oscillator alone, all three)
A = np.array([[-0.8, 0.0, 0.0], [0.5, 0.0, 1.0], [0.0, -(0.09 + 16.0), -0.6]])
B = np.array([[1.0, 0.0], [0.0, 0.0], [0.0, 4.0]])
C = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.5, 0.0, 1.0]])


@pytest.fixture(autouse=True)
def _fresh() -> None:
    forget_kept()


def _fields(r: validated.L1Bound) -> tuple:
    return (r.upper, r.lower, r.certified, r.intervals, r.details)


def _quadrature(b: np.ndarray, c: np.ndarray, a: float, z: float) -> float:
    """int_a^z |c e^{At} b| dt by adaptive quadrature between the sign changes (found on a fine
    grid and refined by Brent's method): a second method, no ball arithmetic and no modes."""

    def h(t: float) -> float:
        return float(c @ sla.expm(A * t) @ b)

    grid = np.linspace(a, z, 1201)
    vals = [h(t) for t in grid]
    cuts = [a]
    for t0, t1, v0, v1 in zip(grid, grid[1:], vals, vals[1:], strict=False):
        if v0 * v1 < 0:
            cuts.append(so.brentq(h, t0, t1, xtol=1e-14))
    cuts.append(z)
    total = 0.0
    for lo, hi in zip(cuts, cuts[1:], strict=False):
        part, err = si.quad(h, lo, hi, epsabs=1e-14, epsrel=1e-12, limit=200)
        assert err < 1e-11
        total += abs(part)
    return total


@pytest.mark.usefixtures("flows_only")
def test_channels_computed_together_are_the_lone_channels_ball_for_ball() -> None:
    """All six channels through the shared flows, exponentials and float side, then each alone
    with every store emptied: the same bounds to the last bit, the same pieces."""
    together = l1_upper_channels(A, B, C, horizon=T)
    flows = len(enclosures._FLOWS)
    assert 0 < flows < 6  # the oscillator's outputs share the flow of the column through x3
    for i in range(3):
        for j in range(2):
            forget_kept()
            alone = l1_upper(A, B[:, j], C[i], horizon=T)
            assert _fields(together[i][j]) == _fields(alone)


def test_shared_flow_points_are_the_lone_flow_points() -> None:
    """Two responses of one reduced (A, b) hold one Flow; its point enclosures are those of a
    Flow built alone (same midpoint, same radius)."""
    from flint import arb_mat

    with enclosures.working_precision(enclosures.PRECISION):
        Ar, b = A[1:, 1:].copy(), B[1:, 1:].copy()
        first = enclosures.Response(Ar, b, np.array([[1.0, 0.0]]), T)
        second = enclosures.Response(Ar, b, np.array([[0.0, 1.0]]), T)
        assert first.flow is second.flow
        for t in (0.0, 0.37, 2.5, T):
            first.state(t)  # computed through the shared flow
        enclosures._FLOWS.clear()
        enclosures._POWERS.clear()
        lone = enclosures.Flow(
            arb_mat([[float(v) for v in row] for row in Ar]),
            arb_mat([[float(v)] for v in b.ravel()]),
            enclosures.inf_norm(arb_mat([[float(v) for v in row] for row in Ar])),
            T,
        )
        for t in (0.0, 0.37, 2.5, T):
            got, ref = second.state(t), lone.at(t)
            assert [str(x) for x in got.entries()] == [str(x) for x in ref.entries()]
            assert all(
                g.mid() == r.mid() and g.rad() == r.rad()
                for g, r in zip(got.entries(), ref.entries(), strict=True)
            )


def test_modal_channels_together_are_the_lone_channels() -> None:
    """Through the modal enclosures (these eigenvalues are simple): the channels computed
    together are, bit for bit, the channels computed alone."""
    together = l1_upper_channels(A, B, C, horizon=T)
    assert len(enclosures._FLOWS) == 0  # no flow was needed
    assert 0 < len(modal._DIAGONALS) < 6  # the channels of one reduced A share its balls
    for i in range(3):
        for j in range(2):
            forget_kept()
            assert _fields(together[i][j]) == _fields(l1_upper(A, B[:, j], C[i], horizon=T))


@pytest.mark.parametrize("kind", ["modal", "flow"])
@pytest.mark.parametrize(("i", "j"), [(0, 0), (1, 0), (2, 0), (1, 1), (2, 1)])
def test_shared_channels_bracket_an_adaptive_quadrature(
    i: int, j: int, kind: str, request: pytest.FixtureRequest
) -> None:
    """Each channel, computed after the others (shared work), brackets the quadrature; the
    quadrature's own error (below 1e-11 per piece) is what the margin allows."""
    if kind == "flow":
        request.getfixturevalue("flows_only")
    l1_upper_channels(A, B, C, horizon=T)
    got = l1_upper(A, B[:, j], C[i], horizon=T)
    exact = _quadrature(B[:, j], C[i], 0.0, T)
    assert got.lower is not None and got.upper is not None
    assert got.lower - 1e-10 <= exact <= got.upper + 1e-10
    assert got.upper - got.lower <= 1e-12 * max(1.0, got.upper)


def test_unreachable_channel_is_zero_and_lag_is_its_closed_form() -> None:
    together = l1_upper_channels(A, B, C, horizon=T)
    assert together[0][1].upper == 0.0 and together[0][1].lower == 0.0  # x1 is not driven by b2
    exact = (1 - math.exp(-0.8 * T)) / 0.8
    lag = together[0][0]
    assert lag.lower is not None and lag.upper is not None
    assert lag.lower <= exact <= lag.upper and lag.upper - lag.lower <= 1e-14


def test_norm_and_chunks_of_a_channel_come_from_one_partition(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The norm and the chunks at two window counts cut the horizon once; the chunks equal
    the chunks computed alone, and each bounds the quadrature over its window."""
    cut = validated._cut
    calls: list[int] = []

    def counted(*args: object, **kw: object) -> object:
        calls.append(1)
        return cut(*args, **kw)  # type: ignore[arg-type]

    monkeypatch.setattr(validated, "_cut", counted)
    b, c = B[:, 1], C[2]
    norm = l1_upper(A, b, c, horizon=T)
    three = l1_chunks(A, b, c, horizon=T, windows=3)
    five = l1_chunks(A, b, c, horizon=T, windows=5)
    assert len(calls) == 1
    assert not isinstance(three, str) and not isinstance(five, str)
    forget_kept()
    assert l1_chunks(A, b, c, horizon=T, windows=5) == five
    assert len(calls) == 2
    assert norm.lower is not None and sum(three) >= norm.lower and sum(five) >= norm.lower
    for m, chunk in enumerate(five):
        exact = _quadrature(b, c, T * m / 5, T * (m + 1) / 5)
        assert exact - 1e-10 <= chunk <= exact * (1 + 1e-9) + 1e-10


@pytest.mark.usefixtures("flows_only")
def test_stores_stay_bounded_and_answers_do_not_change(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(enclosures, "KEPT_FLOWS", 1)
    monkeypatch.setattr(enclosures, "KEPT_POWERS", 1)
    monkeypatch.setattr(validated, "PARTITIONS_KEPT", 2)
    first = l1_upper_channels(A, B, C, horizon=T)
    assert len(enclosures._FLOWS) <= 1 and len(enclosures._POWERS) <= 1
    assert len(validated._PARTITIONS) <= 2
    validated._MEMO.clear()
    again = l1_upper_channels(A, B, C, horizon=T)
    assert [[_fields(r) for r in row] for row in again] == [
        [_fields(r) for r in row] for row in first
    ]
