"""Export the symbolic models: CasADi Functions, generated C code, MATLAB ``.mat`` and JSON.

``workbench export [STUDY] --format casadi|c|mat|json --out DIR`` writes into ``DIR``:

``casadi``  the Functions of :func:`export_functions`, each saved with ``Function.save`` as
            ``<name>.casadi`` (load with ``casadi.Function.load``);
``c``       the same Functions as C from CasADi's code generator, ``<name>.c`` + ``<name>.h``, the
            file named after its Function (compile into a shared library, load with
            ``casadi.external(name, lib)`` or call the C API directly);
``mat``     the matrices of :func:`export_matrices` in ``matrices.mat`` (``scipy.io.savemat``);
``json``    the same matrices in ``matrices.json`` with the study metadata (name, hash, the
            package versions, git commit) and the study's values;

and in every case a ``README.md`` (what each file is and how to load it from MATLAB, Python and
C) and a ``manifest.json``. Nothing is re-derived here: plants, loop, RK4 step and simulator
and the error model come from :mod:`workbench.beam.modal`, :mod:`workbench.control.loop`,
:mod:`workbench.sim.integrators` and :mod:`workbench.control.matching`.

The folder is written atomically: everything goes into a temporary sibling folder that is renamed
to ``DIR`` at the end, so an error leaves no partial output (and an earlier export survives).
An existing ``DIR`` is only replaced if it is empty or an earlier export (it has the manifest).
"""

from __future__ import annotations

import json
import shutil
import tempfile
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from workbench.errors import ParameterError
from workbench.results import Result, git_commit, replace_dir, to_jsonable, versions
from workbench.study import Study

FORMATS = ("casadi", "c", "mat", "json")
MANIFEST = "manifest.json"
MANIFEST_KIND = "beam-workbench export"


def _renamed(f: ca.Function, name: str) -> ca.Function:
    """*f* under another name, same inputs and outputs (an SX Function stays SX)."""
    if f.name() == name:
        return f
    if f.is_a("SXFunction"):
        sx = f.sx_in()
        return ca.Function(name, sx, f.call(sx), f.name_in(), f.name_out())
    mx = f.mx_in()
    return ca.Function(name, mx, f.call(mx), f.name_in(), f.name_out())


def horizon_steps(study: Study) -> int:
    """Steps of the exported simulator: the longest scenario at ``simulation.dt``."""
    longest = max(sc.duration for sc in study.scenarios.values())
    return int(round(longest / study.simulation.dt))


def _loop(study: Study, controller: str, plant: str) -> Any:
    from workbench.beam.modal import plant_for
    from workbench.control.loop import build_closed_loop

    return build_closed_loop(study, controller=controller, plant=plant_for(study, plant))


def export_functions(
    study: Study, *, controller: str = "mrac_smc", plant: str = "design"
) -> dict[str, ca.Function]:
    """The exported CasADi Functions, by name (each Function carries that name).

    Parameters
    ----------
    study : Study
        The study (its ``smc.eta``, ``simulation.dt`` and longest scenario are used).
    controller : str
        Controller of the closed loop (default the paper's ``mrac_smc``).
    plant : {"design", "truth"}
        Plant inside the closed loop.

    Returns
    -------
    dict
        ``plant_design``, ``plant_truth``: ``(x, u, d) -> (xdot, y, tip)``;
        ``closed_loop``: ``(x, d, r, on) -> (xdot, y, u, tip)``;
        ``rk4_step``: one RK4 step of ``simulation.dt``, ``(x, d, r, on)`` -> (the state after
        the step, ``y, u, tip``); the serialised ones are never JIT-compiled stubs;
        ``simulator``: :func:`horizon_steps` steps, ``(x0, d, r, on) -> (x, y, u, tip)`` with
        ``d, r, on`` rows of length ``n_steps`` (held over each step).
    """
    from workbench.beam.modal import plant_for
    from workbench.sim.integrators import rk4_simulator, rk4_step

    loop = _loop(study, controller, plant)
    dt = study.simulation.dt
    return {
        "plant_design": _renamed(plant_for(study, "design").to_casadi(), "plant_design"),
        "plant_truth": _renamed(plant_for(study, "truth").to_casadi(), "plant_truth"),
        "closed_loop": _renamed(loop.rhs, "closed_loop"),
        "rk4_step": _renamed(rk4_step(loop, dt), "rk4_step"),
        "simulator": _renamed(
            rk4_simulator(loop, dt=dt, n_steps=horizon_steps(study), jit=False), "simulator"
        ),
    }


def _col(v: Any) -> np.ndarray:
    arr = np.asarray(v, float)
    return arr.reshape(-1, 1) if arr.ndim <= 1 else arr


def _dense(m: Any) -> np.ndarray:
    return np.asarray(m.toarray() if hasattr(m, "toarray") else m, float)


def export_matrices(study: Study) -> dict[str, np.ndarray]:
    """The model matrices under MATLAB-friendly names (every value a 2-D float array).

    ``M, K`` (free DOFs, clamp removed), ``B_a, B_s`` (columns), ``gamma_a, gamma_s``; per plant
    ``design_A, design_B, design_B_d, design_C, design_D, design_C_tip, design_omega`` and the same
    with ``truth_``; from the error model of the design plant ``theta_star`` (column), ``A_c,
    B_c, Bbar_c, B_1, C_c`` (eq 21 derived, see :mod:`workbench.control.matching`) and
    ``B_c_printed``; ``loop_x0``, the closed loop's initial state.
    """
    from workbench.beam.calibrate import effective_study
    from workbench.beam.fem import BeamModel
    from workbench.beam.modal import matrices, plant_for
    from workbench.control.matching import error_model

    fem = matrices(BeamModel.from_study(effective_study(study)))
    out: dict[str, np.ndarray] = {
        "M": _dense(fem.M),
        "K": _dense(fem.K),
        "B_a": _col(fem.B_a),
        "B_s": _col(fem.B_s),
        "gamma_a": _col(fem.gamma_a),
        "gamma_s": _col(fem.gamma_s),
    }
    for which in ("design", "truth"):
        p = plant_for(study, which)
        out[f"{which}_A"] = _col(p.A)
        out[f"{which}_B"] = _col(p.B_u)
        out[f"{which}_B_d"] = _col(p.B_d)
        out[f"{which}_C"] = np.asarray(p.C, float).reshape(1, -1)
        out[f"{which}_D"] = np.asarray(p.D, float).reshape(1, -1)
        out[f"{which}_C_tip"] = np.asarray(p.C_tip, float).reshape(1, -1)
        out[f"{which}_omega"] = _col(p.natural_frequencies_rad_s)
    em = error_model(plant_for(study, "design"), study.mrac)
    out["theta_star"] = _col(em.theta_star)
    for name in ("A_c", "B_c", "Bbar_c", "B_1", "C_c", "B_c_printed"):
        out[name] = _col(getattr(em, name))
    out["loop_x0"] = _col(_loop(study, "mrac_smc", "design").x0)
    return out


_MEANING = {
    "plant_design": "design plant (plant.design_modes modes): xdot = A x + B u + B_d d, y, tip",
    "plant_truth": "truth plant (plant.truth_modes modes), same signature",
    "closed_loop": "closed-loop right-hand side (MRAC + SMC around the design plant)",
    "rk4_step": "one RK4 step of simulation.dt with d, r, on held over the step",
    "simulator": "the whole horizon: RK4 steps accumulated (mapaccum); rows d, r, on per step",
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
            f"{study.simulation.dt:g} s; the simulator runs {horizon_steps(study)} steps."
        )
    lines += [
        "",
        "## Loading",
        "",
        _HOW[fmt],
    ]
    return "\n".join(lines)


def _signature(f: ca.Function) -> dict[str, Any]:
    def sizes(n: int, name: Any, size: Any) -> list[dict[str, Any]]:
        return [{"name": name(i), "shape": list(size(i))} for i in range(n)]

    return {
        "inputs": sizes(f.n_in(), f.name_in, f.size_in),
        "outputs": sizes(f.n_out(), f.name_out, f.size_out),
    }


def _write_casadi(folder: Path, functions: dict[str, ca.Function]) -> list[str]:
    names = []
    for name, f in functions.items():
        f.save(str(folder / f"{name}.casadi"))
        names.append(f"{name}.casadi")
    return names


def _write_c(folder: Path, functions: dict[str, ca.Function]) -> list[str]:
    names = []
    for name, f in functions.items():
        gen = ca.CodeGenerator(f"{name}.c", {"with_header": True})
        gen.add(f)
        gen.generate(str(folder) + "/")
        names += [f"{name}.c", f"{name}.h"]
    return names


def _write_mat(folder: Path, mats: dict[str, np.ndarray], study: Study) -> list[str]:
    from scipy.io import savemat

    payload: dict[str, Any] = dict(mats)
    payload["study_name"] = study.name
    payload["study_hash"] = study.hash
    savemat(str(folder / "matrices.mat"), payload, do_compression=True, oned_as="column")
    return ["matrices.mat"]


def _write_json(folder: Path, mats: dict[str, np.ndarray], study: Study) -> list[str]:
    doc = {
        "study": study.name,
        "study_hash": study.hash,
        "versions": versions(),
        "git_commit": git_commit(),
        "matrices": {k: {"shape": list(v.shape), "data": v.tolist()} for k, v in mats.items()},
        "study_values": study.model_dump(mode="json"),
    }
    (folder / "matrices.json").write_text(json.dumps(to_jsonable(doc), indent=1, allow_nan=False))
    return ["matrices.json"]


def _target(out: str | Path) -> Path:
    target = Path(out)
    if target.exists() and not target.is_dir():
        raise ParameterError(f"--out must be a folder, got {str(target)!r} (an existing file)")
    if target.is_dir() and any(target.iterdir()):
        manifest = target / MANIFEST
        try:
            ours = json.loads(manifest.read_text()).get("kind") == MANIFEST_KIND
        except (OSError, ValueError, AttributeError):
            ours = False
        if not ours:
            raise ParameterError(
                f"--out must be an empty folder or an earlier export, got {str(target)!r} "
                "(it holds other files, which would be replaced)"
            )
    return target


def command(*, study: Study, fmt: str, out: str | Path) -> Result:
    """Export the study's models in format *fmt* into folder *out* (atomically).

    Parameters
    ----------
    study : Study
        The study.
    fmt : {"casadi", "c", "mat", "json"}
        Export format (see the module docstring).
    out : str or Path
        Target folder; created, or replaced if empty or an earlier export.

    Returns
    -------
    Result
        ``kind="export"``; ``data["files"]``: the paths written (inside *out*), plus
        ``format``, ``out`` and the ``functions`` signatures or ``matrices`` shapes.

    Raises
    ------
    ParameterError
        Unknown format, or *out* not usable.
    """
    if fmt not in FORMATS:
        raise ParameterError(f"--format must be one of {', '.join(FORMATS)}, got {fmt!r}")
    target = _target(out)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=target.parent))
    except OSError as exc:
        raise ParameterError(
            f"--out must be a writable folder, got {str(target)!r} ({exc.strerror})"
        ) from None
    try:
        info: dict[str, Any] = {}
        if fmt in ("casadi", "c"):
            functions = export_functions(study)
            names = (_write_casadi if fmt == "casadi" else _write_c)(tmp, functions)
            info["functions"] = {k: _signature(f) for k, f in functions.items()}
            info["loop_states"] = list(_loop(study, "mrac_smc", "design").state_labels)
        else:
            mats = export_matrices(study)
            names = (_write_mat if fmt == "mat" else _write_json)(tmp, mats, study)
            info["matrices"] = {k: list(v.shape) for k, v in mats.items()}
        names += ["README.md", MANIFEST]
        (tmp / "README.md").write_text(readme(study, fmt, info))
        manifest = {
            "kind": MANIFEST_KIND,
            "format": fmt,
            "study": study.name,
            "study_hash": study.hash,
            "files": names,
            **info,
        }
        (tmp / MANIFEST).write_text(json.dumps(to_jsonable(manifest), indent=1))
        tmp.chmod(0o755)  # mkdtemp makes it private; an export is meant to be shared
        replace_dir(tmp, target)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    data = {"format": fmt, "out": str(target), "files": [str(target / n) for n in names], **info}
    return Result.create("export", data, study_name=study.name, study_hash=study.hash)


def format_text(result: Result) -> str:
    """One line per file written."""
    data = result.data
    lines = [f"exported {data['format']} to {data['out']}:"]
    lines += [f"  {f}" for f in data["files"]]
    return "\n".join(lines)
