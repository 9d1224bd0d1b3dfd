"""Fixtures of the validated l1 norms' tests."""

from __future__ import annotations

import pytest

from workbench.worstcase.validated import l1


@pytest.fixture
def flows_only(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every channel through the flow-based enclosures (the ones with shared stores), as for a
    state matrix whose eigenvalues cannot be isolated."""
    monkeypatch.setattr(l1, "modal_response", lambda *args: None)
