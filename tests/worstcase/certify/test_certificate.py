"""The typed records of the certificate boundary: named statuses, invariants, one serialiser."""

from __future__ import annotations

import pytest

from workbench.worstcase.certify.certificate import (
    CHECK_FAILED,
    HOPELESS,
    PASSED,
    BoxCertificate,
    Failed,
    Recheck,
)

BOX_KEYS = [
    "certified",
    "bound",
    "method",
    "argument",
    "covered_fraction",
    "certificates",
    "tightening_certificates",
    "cover_bound",
    "initial_depth",
    "storage_pieces",
    "probes",
    "leaves",
    "failed",
    "worst_box",
    "factor",
    "reason",
    "wall_s",
]


def test_failed_needs_a_known_status() -> None:
    got = Failed(HOPELESS, "already with psi = 0 ...")
    assert got.status == HOPELESS and got.reason.startswith("already")
    with pytest.raises(ValueError, match="unknown status"):
        Failed("diverged somehow", "a free-text status is refused")


def test_recheck_passes_exactly_with_the_passed_status() -> None:
    ok = Recheck(ok=True, status=PASSED, peak=1.0, delta=[0.5], bound=1.0, wall_s=0.1)
    assert ok.to_dict() == {
        "reason": None,
        "peak": 1.0,
        "delta": [0.5],
        "bound": 1.0,
        "wall_s": 0.1,
    }
    bad = Recheck.failed(CHECK_FAILED, "P is not positive definite")
    assert not bad.ok and bad.status == CHECK_FAILED
    with pytest.raises(ValueError):
        Recheck(ok=True, status=CHECK_FAILED)
    with pytest.raises(ValueError):
        Recheck(ok=False, status=PASSED, reason="x")
    with pytest.raises(ValueError):
        Recheck.failed(CHECK_FAILED, "")


def test_box_certificate_document_has_the_keys_of_the_json() -> None:
    none = BoxCertificate.none("no adaptive certifier")
    doc = none.to_dict()
    assert list(doc) == BOX_KEYS
    assert doc["bound"] is None and not doc["certified"] and doc["method"] == "none"
    with pytest.raises(ValueError):
        BoxCertificate(
            certified=True,
            bound=None,
            method="m",
            argument="",
            covered_fraction=1.0,
            certificates=1,
            reason=None,
            wall_s=0.0,
        )
