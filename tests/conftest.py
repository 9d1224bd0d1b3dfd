"""Test-wide settings.

Property tests (hypothesis) draw their examples deterministically by default, so that the
README's test command gives the same verdict on every machine and every run; a fuzzer that finds
a new failing input then fails for whoever finds it first, not at random in someone's CI.
``HYPOTHESIS_PROFILE=explore`` draws fresh random examples on each run, to look for new
failures (a failure it finds belongs in the tests as an explicit example).
"""

from __future__ import annotations

import os

from hypothesis import settings

settings.register_profile("default", derandomize=True, print_blob=True)
settings.register_profile("explore", derandomize=False, print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))
