"""The Claim record: verdicts, the prove JSON entry it gives back, its table."""

from __future__ import annotations

from typing import get_args

import pytest

from workbench.verify.claim import VERDICTS, Claim, Verdict


def test_verdicts_are_the_literal_and_others_are_refused() -> None:
    assert VERDICTS == get_args(Verdict) == ("holds", "fails", "inconclusive")
    with pytest.raises(ValueError, match="verdict must be one of holds, fails, inconclusive"):
        Claim("x", "1", "s", verdict="true", margin=None, method="m")  # type: ignore[arg-type]


def test_from_dict_refuses_a_malformed_entry() -> None:
    with pytest.raises(ValueError, match="'id'"):
        Claim.from_dict({"verdict": "holds"})
    with pytest.raises(ValueError, match="verdict must be one of"):
        Claim.from_dict({"id": "x", "verdict": "maybe"})
