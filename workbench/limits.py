"""Size limits of studies and command-line options, and a fail-fast memory estimate.

A study or an option that asks for ten million beam elements or a billion simulation steps
would run for hours or exhaust the machine's memory before failing. The limits below are far
beyond every study of the paper (six elements, 40 000 steps, 200 simulations) yet small enough
to finish; :func:`require_memory` refuses, before any work, a job whose estimated memory exceeds
what the machine has available. Both raise a one-line
:class:`~workbench.errors.ParameterError` naming the field or option.
"""

from __future__ import annotations

import os

from workbench.errors import ParameterError

__all__ = [
    "MAX_BUDGET",
    "MAX_ELEMENTS",
    "MAX_GRID_POINTS",
    "MAX_MODES",
    "MAX_SEEDS",
    "MAX_STARTS",
    "MAX_STEPS",
    "MAX_SWEEP_VALUES",
    "MAX_WORKERS",
    "available_memory",
    "require_memory",
    "simulation_bytes",
]

MAX_ELEMENTS = 5_000  # beam.elements, --elements (1000 take 44 s today: raise with the mesh speed)
MAX_MODES = 100  # plant.design_modes, plant.truth_modes
MAX_STEPS = 2_000_000  # integration steps of one simulation (duration / dt), 50x the paper's
MAX_BUDGET = 100_000  # worstcase.budget, --budget (simulations of one search)
MAX_STARTS = 100  # worstcase.starts
MAX_SEEDS = 100_000  # --seeds (Monte Carlo runs per grid point)
MAX_SWEEP_VALUES = 1_000  # values of one sweep axis
MAX_GRID_POINTS = 10_000  # points of one sweep grid (product of the axes)
MAX_WORKERS = 256  # --workers

#: Bytes per stored sample and state (float64), times the copies a simulation keeps (the raw
#: trajectory, its output samples, the metrics' work arrays).
_BYTES_PER_VALUE = 8 * 4


def available_memory() -> int | None:
    """Bytes of memory available to a new job (``MemAvailable``), or None when unknown."""
    try:
        with open("/proc/meminfo", encoding="ascii") as handle:
            for line in handle:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (OSError, ValueError, AttributeError):
        return None


def simulation_bytes(steps: int, states: int, runs: int = 1) -> int:
    """Estimated bytes of *runs* simulations of *steps* steps with *states* states each."""
    return int(steps) * (int(states) + 4) * int(runs) * _BYTES_PER_VALUE


def require_memory(need: int, what: str, available: int | None = None) -> None:
    """Raise a ParameterError when *need* bytes exceed the available memory.

    Parameters
    ----------
    need
        Estimated bytes of the job.
    what
        The fields or options responsible, named in the message (e.g.
        ``"--seeds 100000 with scenarios.fig3.duration / simulation.dt = 40000 steps"``).
    available
        Bytes available (default: :func:`available_memory`); unknown means no check.
    """
    have = available_memory() if available is None else available
    if have is not None and need > have:
        raise ParameterError(
            f"{what} must fit in memory: it needs about {need / 2**30:.3g} GiB, "
            f"more than the {have / 2**30:.3g} GiB available"
        )
