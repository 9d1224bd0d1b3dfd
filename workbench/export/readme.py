"""The README of an export folder: what each exported Function or matrix is, how to load it.

:func:`readme` writes it from the signatures or shapes the export collected; ``_HOW`` holds the
loading instructions per format (Python, MATLAB, C).
"""

from __future__ import annotations

from typing import Any

from workbench.export.symbolic import block_steps, horizon_steps
from workbench.results.record import git_commit, versions
from workbench.study.model import Study

MANIFEST = "manifest.json"  # the machine-readable list of the files, named in the README

_MEANING = {
    "plant_design": "design plant (plant.design_modes modes): xdot = A x + B u + B_d d, y, tip",
    "plant_truth": "truth plant (plant.truth_modes modes), same signature",
    "closed_loop": "closed-loop right-hand side (MRAC + SMC around the design plant)",
    "rk4_step": "one RK4 step of simulation.dt with d, r, on held over the step",
    "simulator": "a block of RK4 steps (mapaccum); rows d, r, on per step; chain blocks from "
    "the last state for longer runs",
    "M": "FEM mass matrix (free DOFs [w_2, w_2', ..., w_n, w_n'], clamp removed)",
    "K": "FEM stiffness matrix (same DOFs)",
    "B_a": "actuator coupling: M q'' + K q = -B_a e_a (eq 10)",
    "B_s": "sensor coupling: gamma_s e_s = B_s' q",
    "theta_star": "matching controller parameters [theta_1*; theta_2*; theta_3*; theta_4*]",
    "A_c": "eq 21 closed-loop matrix at theta*",
    "B_c": "eq 21 input matrix, derived [B_p; g; 0] (B_c_printed: as printed, [B_p; 0; 0])",
    "Bbar_c": "B_c theta_4* (eq 22)",
    "B_1": "A_c Bbar_c + p0 Bbar_c (eq 24)",
    "C_c": "output column, C_c' = [C_p', 0, 0]",
    "B_c_printed": "eq 21's B_c exactly as printed, [B_p; 0; 0]",
    "gamma_a": "actuator capacitance term gamma (eq 5)",
    "gamma_s": "sensor capacitance term gamma (eq 5); e_s = B_s' q / gamma_s",
    "loop_x0": "initial state of the closed loop (state order as in the casadi/c export)",
}

_HOW = {
    "casadi": """Python (CasADi >= 3.6):

    import casadi
    f = casadi.Function.load("simulator.casadi")
    out = f(x0=x0, d=d, r=r, on=on)        # out["x"], out["y"], out["u"], out["tip"]

One call covers one block of steps (the row length of `d`); for a longer run, call it again
from the last state, `x0 = out["x"][:, -1]`, with the next block of `d, r, on` (zero-padded at
the end, keeping only the steps asked for). The chained outputs are bit for bit those of one
long call; `workbench.export.write.simulate_chained` does this loop.

MATLAB (CasADi for MATLAB): `f = casadi.Function.load('simulator.casadi');
out = f('x0', x0, 'd', d, 'r', r, 'on', on);`

C: use `workbench export --format c` (these files hold CasADi's serialised expression graphs).
""",
    "c": """Each `<name>.c` holds the Function `<name>` (CasADi's C API: `<name>`, `<name>_work`,
`<name>_n_in`, ... declared in `<name>.h`). Build a shared library and load it:

    gcc -O2 -shared -fPIC rk4_step.c -o rk4_step.so -lm

Python: `f = casadi.external("rk4_step", "./rk4_step.so"); f(x, d, r, on)`.
MATLAB (CasADi for MATLAB): `f = casadi.external('rk4_step', './rk4_step.so');`.
C: `#include "rk4_step.h"`, size the work vectors with `rk4_step_work(&sz_arg, &sz_res,
&sz_iw, &sz_w)` and call `rk4_step(arg, res, iw, w, 0)` (arguments in the order listed above,
dense, column-major).
""",
    "mat": """MATLAB: `S = load('matrices.mat');
sys = ss(S.design_A, S.design_B, S.design_C, S.design_D);`
Python: `S = scipy.io.loadmat("matrices.mat"); A = S["design_A"]`. Also `study_name`, `study_hash`.
C: read the JSON export instead.
""",
    "json": """Python: `doc = json.load(open("matrices.json"));
A = numpy.array(doc["matrices"]["design_A"]["data"])` (every matrix is 2-D, row-major lists).
MATLAB: `doc = jsondecode(fileread('matrices.json')); A = doc.matrices.design_A.data;`
The file also holds `study`, `study_hash`, `versions`, `git_commit` and `study_values`.
""",
}


def readme(study: Study, fmt: str, info: dict[str, Any]) -> str:
    """The README of an export folder: what each file is and how to load it."""
    lines = [
        f"# Model export ({fmt}) of study `{study.name}`",
        "",
        f"Study hash `{study.hash}`, workbench commit `{git_commit()}`, "
        f"CasADi {versions().get('casadi')}. Written by `workbench export --format {fmt}`.",
        "",
        "## Files",
        "",
    ]
    for name, sig in info.get("functions", {}).items():
        ins = ", ".join(f"{a['name']}[{a['shape'][0]}x{a['shape'][1]}]" for a in sig["inputs"])
        outs = ", ".join(f"{a['name']}[{a['shape'][0]}x{a['shape'][1]}]" for a in sig["outputs"])
        files = f"`{name}.casadi`" if fmt == "casadi" else f"`{name}.c`, `{name}.h`"
        lines.append(f"- {files}: {_MEANING.get(name, name)}; `({ins}) -> ({outs})`")
    if "matrices" in info:
        lines.append(f"- `matrices.{fmt}` ({study.calibration.mode} parameters), every one 2-D:")
        for name, shape in info["matrices"].items():
            base = name.split("_", 1)[1] if name.startswith(("design_", "truth_")) else name
            meaning = _MEANING.get(name) or {
                "A": "plant state matrix",
                "B": "plant input matrix (u)",
                "B_d": "disturbance input matrix (d enters with u)",
                "C": "plant output (sensor voltage or tip)",
                "D": "feed-through (0)",
                "C_tip": "tip displacement output",
                "omega": "natural frequencies (rad/s)",
            }.get(base, name.replace("_", " "))
            lines.append(f"  - `{name}` {shape[0]}x{shape[1]}: {meaning}")
    lines.append(f"- `README.md`: this file; `{MANIFEST}`: the same list, machine-readable.")
    if "loop_states" in info:
        lines += ["", "Closed-loop state order (`x`, `x0`): " + ", ".join(info["loop_states"])]
        lines.append(
            f"Controller mrac_smc with eta = {study.smc.eta:g} (smc.eta); step "
            f"{study.simulation.dt:g} s; one simulator call runs {block_steps(study)} steps "
            f"({horizon_steps(study)} steps, the longest scenario, take "
            f"{-(-horizon_steps(study) // block_steps(study))} chained calls)."
        )
    lines += [
        "",
        "## Loading",
        "",
        _HOW[fmt],
    ]
    return "\n".join(lines)
