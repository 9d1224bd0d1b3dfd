"""The README's determinism statement, on this machine: a simulation and a certificate computed
here are bit for bit the same in a fresh process with the other BLAS thread setting (one thread
against one per core).

Across machines only agreement to a tolerance is promised (see the README's Reproducibility
section); what can be asserted everywhere is that one machine gives one answer, whatever the
process or the BLAS thread count.
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from typing import Any

import numpy as np

# A short compiled simulation (the study's default JIT) and the certified bound of the fixed
# controller with the compensator at eta = 4 (small gain and star-norm LMI: solver floats
# proposed to an exact re-check), each as bits: a SHA-256 of the arrays, the bound's float.hex.
SCRIPT = r"""
import hashlib, json
import numpy as np
from workbench.control.loop import build_closed_loop
from workbench.plant.from_study import plant_for
from workbench.sim.simulate import simulate_scenario
from workbench.study.model import load_study, with_overrides
from workbench.worstcase.certify.dispatch import certify_bound
from workbench.worstcase.problem import build_problem


def simulation_digest():
    study = with_overrides(
        load_study(), {"scenarios.fig2.duration": 2.0, "scenarios.fig2.control_on": 0.5}
    )
    tr = simulate_scenario(study, "fig2", "mrac_smc")
    h = hashlib.sha256()
    for a in (tr.t, tr.y, tr.u, tr.theta):
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


def certificate():
    study = with_overrides(load_study(), {"worstcase.horizon": 2.0, "worstcase.grid": 0.01})
    loop = build_closed_loop(
        study, controller="fixed_smc", plant=plant_for(study, "design"), eta=4.0
    )
    cert = certify_bound(build_problem(study, controller="fixed_smc", loop=loop, jit=False))
    return {"certified": cert.certified, "method": cert.method, "bound": cert.bound.hex()}


if __name__ == "__main__":
    print(json.dumps({"simulation": simulation_digest(), "certificate": certificate()}))
"""


def _here() -> dict[str, Any]:
    namespace: dict[str, Any] = {"__name__": "reproducibility"}
    exec(compile(SCRIPT, "reproducibility", "exec"), namespace)
    return {
        "simulation": namespace["simulation_digest"](),
        "certificate": namespace["certificate"](),
    }


def test_a_simulation_and_a_certificate_are_bit_identical_in_a_fresh_process() -> None:
    # the fresh process runs the other BLAS thread setting: one thread where this process has
    # a thread per core, a thread per core where pytest-xdist set one (tests/conftest.py)
    one = os.environ.get("OPENBLAS_NUM_THREADS") == "1"
    threads = str(os.cpu_count() or 2) if one else "1"
    env = {**os.environ, "OPENBLAS_NUM_THREADS": threads, "OMP_NUM_THREADS": threads}
    fresh = subprocess.Popen(  # meanwhile, the same computations in this process
        [sys.executable, "-c", SCRIPT], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    try:
        here = _here()
        out, err = fresh.communicate(timeout=600)
    finally:
        fresh.kill()
    assert fresh.returncode == 0, err.decode()[-3000:]
    there = json.loads(out.decode().splitlines()[-1])
    assert here["certificate"]["certified"] is True  # its exact/ball re-check passed
    assert np.isfinite(float.fromhex(here["certificate"]["bound"]))
    assert there == here
    assert len(here["simulation"]) == len(hashlib.sha256().hexdigest())
