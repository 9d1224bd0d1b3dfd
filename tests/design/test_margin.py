"""The strict KYP margin of W_m(s)(s + p0): proven over the rationals, against the SPR region."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.design.margin import design_margin, g_triple, kyp_margin
from workbench.study.model import load_study
from workbench.verify.exact import exact_margin
from workbench.verify.lmi import kyp_lmi


def test_the_papers_design_has_no_strict_margin() -> None:
    m = design_margin(load_study().mrac)  # p0 = b1 = 1: on the SPR boundary
    assert m.margin is None
    assert m.spr is False
    assert m.analytic == pytest.approx(0.0, abs=1e-15)


@pytest.mark.parametrize(("p0", "b1"), [(0.5, 1.0), (0.9, 1.0), (1.0, 4.0), (2.0, 8.0)])
def test_margin_inside_the_spr_region_is_proven_and_below_the_numeric_one(p0, b1) -> None:
    m = kyp_margin(k_m=1.0, p0=p0, b1=b1, b0=101.0)
    assert m.spr is True  # exact Sturm test, an independent method
    assert m.margin is not None and m.margin > 0
    assert m.numeric is not None and m.margin <= m.numeric


@pytest.mark.parametrize(("p0", "b1"), [(1.0, 1.0), (1.5, 1.0), (3.0, 2.0)])
def test_no_margin_outside_the_region(p0, b1) -> None:
    # analytic: W_m(s)(s + p0) is SPR iff 0 < p0 < b1 (even part p0 b0 + (b1 - p0) w^2)
    assert kyp_margin(k_m=1.0, p0=p0, b1=b1, b0=101.0).margin is None


def test_margin_grows_with_the_distance_to_the_boundary() -> None:
    near = kyp_margin(k_m=1.0, p0=0.99, b1=1.0, b0=101.0).margin
    far = kyp_margin(k_m=1.0, p0=0.5, b1=1.0, b0=101.0).margin
    assert near is not None and far is not None and near < far


def test_exact_margin_rejects_a_tampered_certificate() -> None:
    sys = g_triple(1.0, 0.5, 1.0, 101.0)
    lmi = kyp_lmi(sys, strict=True, solvers=("CLARABEL",))
    assert lmi.P is not None and lmi.margin is not None
    good = exact_margin(sys.A, sys.B, sys.C, lmi.P, lmi.margin)
    assert good["margin"] is not None
    # a P that is not a Lyapunov matrix of A: Q indefinite, nothing can be proven
    bad = exact_margin(sys.A, sys.B, sys.C, -lmi.P, lmi.margin)
    assert bad["margin"] is None
    # claiming far more than P gives: only a halved value (<= the true relative margin) passes
    big = exact_margin(sys.A, sys.B, sys.C, lmi.P, 10.0)
    assert big["margin"] is not None and big["margin"] <= lmi.margin * (1 + 1e-9)


def test_exact_margin_is_a_lower_bound_on_the_eigenvalue_margin() -> None:
    sys = g_triple(1.0, 0.3, 2.0, 50.0)
    lmi = kyp_lmi(sys, strict=True, solvers=("CLARABEL",))
    got = exact_margin(sys.A, sys.B, sys.C, lmi.P, lmi.margin)["margin"]
    P = 0.5 * (lmi.P + lmi.P.T)
    Q = -(P @ sys.A + sys.A.T @ P)
    nP, nA = np.linalg.norm(P, 2), np.linalg.norm(sys.A, 2)
    assert got <= np.linalg.eigvalsh(P).min() / nP * (1 + 1e-9)
    assert got <= np.linalg.eigvalsh(Q).min() / (nP * nA) * (1 + 1e-9)
