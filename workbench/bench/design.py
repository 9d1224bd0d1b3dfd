"""``workbench bench --only design``: the default study's redesign against the 2-minute target.

No peer tool re-tunes this controller to certified figures, so the reference is the issue's
target of 120 s on a 2-core machine: ``ratio`` = 120 / wall seconds (above 1 meets it). CPU
seconds of this process and its finished children are reported beside the wall time, because on
a shared machine the wall time mostly measures the other users. Beside the certified bounds
(the chosen design's, the box's) stand the peaks found (lower bounds) and the box's found/bound.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from pathlib import Path
from typing import Any

TARGET_S = 120.0


def _cpu() -> float:
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def design_default() -> dict[str, Any]:
    """Time ``workbench design`` on the default study; report the figures the issue targets."""
    from workbench.design.retune import retune
    from workbench.study.model import load_study

    study = load_study()
    folder = Path(tempfile.mkdtemp(prefix="workbench-design-bench-"))
    try:
        cpu0, t0 = _cpu(), time.perf_counter()
        result = retune(study=study, out=folder / "redesign.toml")
        wall, cpu = time.perf_counter() - t0, _cpu() - cpu0
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    d = result.data
    box = d["robust"]["bound"]
    paper_found = d["paper"]["found"]
    chosen = d["chosen"]
    return {
        "workbench_s": wall,
        "cpu_s": cpu,
        "peer": f"target: {TARGET_S:.0f} s on 2 cores (no peer tool does this)",
        "peer_s": TARGET_S,
        "ratio": TARGET_S / wall,
        "chosen_bound": chosen["bound"],
        "paper_found": paper_found,
        "bound_over_paper_found": None
        if chosen["bound"] is None
        else chosen["bound"] / paper_found,
        "kyp_margin": chosen["kyp_margin"],
        "control_peak_v": chosen["control_peak_v"],
        "robust": d["robust"]["certified"],
        "robust_bound": d["robust"]["bound"].get("bound"),
        "box_certificates": d["robust"]["bound"].get("certificates"),
        "box_wall_s": d["robust"]["bound"].get("wall_s"),
        "chosen_found": chosen["found"],
        "box_largest_found": box.get("largest_found"),
        "box_found_over_bound": None
        if not box.get("bound") or box.get("largest_found") is None
        else box["largest_found"] / box["bound"],
        "box_leaves": len(box.get("leaves") or []),
    }
