"""The README's determinism statement, on this machine: a simulation, a found peak and the
certificates of every family (the fixed controller with the compensator, the adaptive loop's
excursion fixed point and windowed argument, a sub-box of a plant box, the linear and the
compensated loop on the three-mode truth plant) computed here are bit for bit the same in a
fresh process with the other BLAS thread setting (one thread against one per core) and the other
number of threads for the storage LMIs (one against two, ``WORKBENCH_SOLVER_THREADS``).

So every assertion of the other tests on these computations holds under either setting. CI
relies on this test instead of re-running the certificate tests under the other setting (which
covered each of them, at about 80 s); a code path that none of these computations takes is not
covered.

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

from workbench.runtime.threads import VARIABLE

# A short compiled simulation (the study's default JIT), the peak a seeded gradient search
# finds, and certified bounds, each as bits (a SHA-256 of the arrays, a float's hex): the fixed
# controller with the compensator at eta = 4 (small gain and star-norm LMI: solver floats
# proposed to an exact re-check); mrac_smc through the dispatcher, which runs both adaptive
# methods (the excursion fixed point over its c scan, and the windowed argument with its
# re-centring, dissipation LMIs and ball re-check); one sub-box of the redesign's plant box;
# the fixed controller without and with the compensator on the three-mode truth plant.
SCRIPT = r"""
import hashlib, json
from pathlib import Path
import numpy as np
import workbench
from workbench.control.loop import build_closed_loop
from workbench.plant.from_study import plant_for
from workbench.sim.simulate import simulate_scenario
from workbench.study.model import load_study, with_overrides
from workbench.worstcase.certify.box.subbox import certify_sub_box
from workbench.worstcase.certify.dispatch import certify_bound
from workbench.worstcase.problem import build_problem
from workbench.worstcase.search.ocp import solve_ocp


def simulation_digest():
    study = with_overrides(
        load_study(), {"scenarios.fig2.duration": 2.0, "scenarios.fig2.control_on": 0.5}
    )
    tr = simulate_scenario(study, "fig2", "mrac_smc")
    h = hashlib.sha256()
    for a in (tr.t, tr.y, tr.u, tr.theta):
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


def _bits(cert):
    h = hashlib.sha256()
    for key in sorted(cert.arrays):
        h.update(key.encode())
        h.update(np.ascontiguousarray(np.asarray(cert.arrays[key], float)).tobytes())
    tried = [m["method"] for m in cert.details.get("methods_tried", [])]
    bound = None if cert.bound is None else cert.bound.hex()
    return {"certified": cert.certified, "method": cert.method, "tried": tried, "bound": bound,
            "arrays": h.hexdigest()}


def certificates():
    study = with_overrides(load_study(), {"worstcase.horizon": 2.0, "worstcase.grid": 0.01})
    loop = build_closed_loop(
        study, controller="fixed_smc", plant=plant_for(study, "design"), eta=4.0
    )
    fixed_smc = certify_bound(build_problem(study, controller="fixed_smc", loop=loop, jit=False))
    truth = {  # the three-mode truth plant: larger matrices through LAPACK and BLAS
        c: _bits(certify_bound(build_problem(study, controller=c, plant="truth", jit=False)))
        for c in ("fixed", "fixed_smc")
    }
    problem = build_problem(study, controller="mrac_smc", jit=False)
    adaptive = certify_bound(problem)
    found = solve_ocp(problem, budget=8, starts=1, seed=3)
    path = Path(workbench.__file__).parent / "studies" / "paper-redesign.toml"
    redesign = with_overrides(load_study(path), {"worstcase.horizon": 2.0})
    box = {"omega_scale": [0.98, 1.0], "zeta_scale": [0.99, 1.01], "kp_scale": [0.99, 1.01]}
    sub = certify_sub_box((redesign, box, "mrac_smc", (1.0,), False))
    return {
        "fixed_smc": _bits(fixed_smc),
        "truth": truth,
        "mrac_smc": _bits(adaptive),
        "found": float(found.best_value).hex(),
        "sub_box": {"certified": sub["certified"], "bound": float(sub["bound"]).hex()},
    }


if __name__ == "__main__":
    print(json.dumps({"simulation": simulation_digest(), "certificates": certificates()}))
"""


def _here() -> dict[str, Any]:
    namespace: dict[str, Any] = {"__name__": "reproducibility"}
    exec(compile(SCRIPT, "reproducibility", "exec"), namespace)
    return {
        "simulation": namespace["simulation_digest"](),
        "certificates": namespace["certificates"](),
    }


def test_a_simulation_a_search_and_the_certificates_are_bit_identical_in_a_fresh_process() -> None:
    # the fresh process runs the other BLAS thread setting: one thread where this process has
    # a thread per core, a thread per core where pytest-xdist set one (tests/conftest.py)
    one = os.environ.get("OPENBLAS_NUM_THREADS") == "1"
    threads = str(os.cpu_count() or 2) if one else "1"
    env = {**os.environ, "OPENBLAS_NUM_THREADS": threads, "OMP_NUM_THREADS": threads}
    # and the other number of threads for the storage LMIs' batches (workbench.runtime.threads)
    solvers = "2" if os.environ.get(VARIABLE) == "1" else "1"
    env[VARIABLE] = solvers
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
    certs = here["certificates"]
    # each re-check passed (a certificate is certified only then), with the method expected
    assert certs["fixed_smc"]["certified"] is True
    assert certs["mrac_smc"]["certified"] is True
    assert certs["mrac_smc"]["tried"] == ["excursion_fixed_point", "windowed_excursion"]
    assert certs["sub_box"]["certified"] is True
    assert all(c["certified"] is True for c in certs["truth"].values())
    found = float.fromhex(certs["found"])
    assert 0 < found <= float.fromhex(certs["mrac_smc"]["bound"])  # the bound is above it
    assert there == here
    assert len(here["simulation"]) == len(hashlib.sha256().hexdigest())
