"""The command line's contract: exit statuses and the JSON each ``--json`` prints.

One table, kept here and rendered into the CLI reference of the documentation
(``docs/``), so that the documentation and the code cannot drift apart. Every command that takes
``--json`` prints exactly one JSON document on stdout, with at least these keys.
"""

from __future__ import annotations

__all__ = ["EXIT_STATUSES", "JSON_KEYS"]

#: Exit status -> what it means.
EXIT_STATUSES: dict[int, str] = {
    0: "success (``workbench -h`` too)",
    1: "internal error: a bug, printed as one line (``WORKBENCH_DEBUG=1`` shows the traceback)",
    2: (
        "user or environment error: a bad option or study value, a missing or unreadable file, "
        "an output that would overwrite foreign files, a full disk, a closed stdout, a dask "
        "scheduler lost mid-sweep (the output then holds the finished points); one line "
        "on stderr naming the parameter, its allowed range and what was given"
    ),
    130: "interrupted (Ctrl-C); results saved earlier are intact",
}

#: Subcommand -> the JSON its ``--json`` prints (at least these keys; every document also has
#: ``provenance``: the study hash, package versions and git commit).
JSON_KEYS: dict[str, str] = {
    "run": (
        "``study``, ``study_hash``, ``code_version``, ``steps`` (each with ``name`` and "
        "``status``), ``html``, ``pdf`` (or null), ``pages``, ``report_s``, ``wall_s``"
    ),
    "report": "``html``, ``pdf`` (or null), ``pages``, ``html_bytes``, ``sections``, ``render_s``",
    "modes": (
        "``elements``; ``bare.hz``, ``bare.rad_s``; ``with_patches.hz``, ``with_patches.rad_s`` "
        "(first three modes, study parameters as given, no calibration unless the study asks "
        "for it); ``paper.bare_hz``, ``paper.with_patches_hz`` (Table III)"
    ),
    "simulate": (
        "``scenario``; ``controllers.<name>.{rms, peak, rms_after_on, control_rms}`` for "
        "``open_loop``, ``fixed``, ``fixed_smc``, ``mrac``, ``mrac_smc``, ``ideal``; ``setup`` "
        "(the plant and controller actually simulated)"
    ),
    "prove": (
        "``claims``: list of ``{id, equation, statement, verdict, margin, method, evidence}``; "
        "``verdict`` is one of ``holds``, ``fails``, ``inconclusive``"
    ),
    "worstcase": (
        "``controller``, ``objective``, ``dbar``, ``horizon_s``, ``found``, ``bound`` (or null), "
        "``fraction_of_bound``, ``bound_details`` (``certified``, ``method``, ``assumptions``, "
        "``reason`` when null, ``candidates``), ``method``, ``simulations``, ``wall_s``, "
        "``setup``"
    ),
    "design": (
        "``pareto`` (points with ``parameters``, ``bound``, ``found``, ``kyp_margin``, "
        "``control_peak_v``, ``control_rms``), ``chosen``, ``limits.control_peak_v``, "
        "``paper``, ``robust``; writes a complete study file"
    ),
    "sweep": (
        "``points``: one entry per grid point, parameter values, ``status`` (``done``, "
        "``error`` or ``missing``) and metrics, in a deterministic order; ``complete``; "
        "``lost`` (null, or why the dask scheduler stopped the sweep early)"
    ),
    "export": "``files``: the paths written",
    "new": "``file``: the study written (complete, commented, generated from the schema)",
    "bench": (
        "``benchmarks``: ``{name: {workbench_s, peer, peer_s, ratio, ...}}``, the workbench and "
        "its peer measured in the same run; ``certified_coverage``: ``{designs, "
        "certified_fraction, found_over_bound: {median, worst}, seconds_per_certificate}``; "
        "with ``--study FILE`` (the benchmarks that take a study run on it), ``study``: "
        "``{name, hash}``"
    ),
}
