"""A user's own plant: the two-mode plant of the adaptive tests' conftest (modes at 8 and 30
rad/s, a non-modal python-control realisation), certified end to end as ``workbench
worstcase`` certifies it, re-checked and attacked: mrac_smc here, mrac in
``test_user_plant.py``."""

from __future__ import annotations

from typing import Any

import pytest


@pytest.mark.slow
def test_a_users_two_mode_plant_is_certified_and_above_every_attack_with_smc(
    user_plant_is_certified: Any, attack_signals: Any, user_plant: Any
) -> None:
    """See :func:`_user_plant_is_certified` in the conftest (mrac_smc)."""
    user_plant_is_certified(attack_signals, user_plant, "mrac_smc")
