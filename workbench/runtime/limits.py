"""Size limits of studies and command-line options, and a fail-fast memory estimate.

A study or an option that asks for ten million beam elements or a billion simulation steps
would run for hours or exhaust the machine's memory before failing. The limits below are far
beyond every study of the paper (six elements, 40 000 steps, 200 simulations) yet small enough
to finish; :func:`require_memory` refuses, before any work, a job whose estimated memory exceeds
what the machine has available. Both raise a one-line
:class:`~workbench.errors.ParameterError` naming the field or option.

One estimate serves every job: :func:`simulation_bytes` for the runs a process holds at once
(a scenario's trajectory; a Monte Carlo process's lanes, which keep no state history), times
the processes that hold them (Monte Carlo processes, sweep workers), plus
:func:`samples_bytes` for the per-run metrics the parent collects.
"""

from __future__ import annotations

import os
from typing import Any

from workbench.errors import ParameterError

__all__ = [
    "MAX_BOX_CERTIFICATES",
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
    "loop_states",
    "require_memory",
    "samples_bytes",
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
MAX_BOX_CERTIFICATES = 2_000  # design --box-budget (sub-box certificates, about 20-40 s each)

#: Bytes per stored sample and state (float64), times the copies a simulation keeps (the raw
#: trajectory, its output samples, the metrics' work arrays).
_BYTES_PER_VALUE = 8 * 4
#: Bytes per collected metric value: a Python float in a list (pointer and object, 32 bytes)
#: as a worker returns it, then two float64 copies (the point's samples, the result's array).
_BYTES_PER_SAMPLE = 32 + 2 * 8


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
    """Estimated bytes of *runs* simulations of *steps* steps with *states* states each.

    Each step keeps its *states* and four signal rows (inputs ``d, r, on`` and an output, or a
    weight); ``states = 0`` for runs that keep no state history (Monte Carlo summaries).
    """
    return int(steps) * (int(states) + 4) * int(runs) * _BYTES_PER_VALUE


def samples_bytes(values: int) -> int:
    """Estimated bytes of *values* per-run metric values collected from worker processes."""
    return int(values) * _BYTES_PER_SAMPLE


def loop_states(study: Any, plant: str) -> int:
    """States of the study's closed loop on its *plant* (``"design"`` or ``"truth"``).

    Counted from the study's sizes without building the plant: two per mode, the filters
    ``w1, w2`` (``n - 1`` each, the degree of ``mrac.lambda_den``), ``phi`` and ``theta``
    (``2n`` each), the reference model (degree of ``mrac.reference_den``) and the filtered
    differentiator's state (counted always: an upper bound).
    """
    modes = study.plant.design_modes if plant == "design" else study.plant.truth_modes
    m = study.mrac
    return 2 * modes + 2 * (len(m.lambda_den) - 1) + 2 * len(m.gamma) + len(m.reference_den)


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
