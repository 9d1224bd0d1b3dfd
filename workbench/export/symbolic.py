"""The symbolic models an export holds: the CasADi Functions and the model matrices.

:func:`export_functions` gives the plants, the closed loop, one RK4 step and a block simulator
(:func:`block_steps` steps per call; :func:`simulate_chained` runs it over any length);
:func:`export_matrices` gives the FEM, plant and error-model matrices under MATLAB-friendly
names. Nothing is re-derived here: they come from :mod:`workbench.plant.from_study`,
:mod:`workbench.control.loop`, :mod:`workbench.sim.integrators` and
:mod:`workbench.control.matching`. :mod:`workbench.export.write` writes them to files.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from workbench.study.model import Study


def _renamed(f: ca.Function, name: str) -> ca.Function:
    """*f* under another name, same inputs and outputs (an SX Function stays SX)."""
    if f.name() == name:
        return f
    if f.is_a("SXFunction"):
        sx = f.sx_in()
        return ca.Function(name, sx, f.call(sx), f.name_in(), f.name_out())
    mx = f.mx_in()
    return ca.Function(name, mx, f.call(mx), f.name_in(), f.name_out())


BLOCK_STEPS = 1000


def horizon_steps(study: Study) -> int:
    """Steps of the longest scenario at ``simulation.dt`` (what chained simulator calls cover)."""
    longest = max(sc.duration for sc in study.scenarios.values())
    return int(round(longest / study.simulation.dt))


def block_steps(study: Study) -> int:
    """Steps of one call of the exported simulator: :data:`BLOCK_STEPS`, or fewer for a short study.

    A serialised CasADi Function stores the sparsity pattern of every input and output in full
    (8 bytes written as 16 characters per index), so a 14-state simulator over 40 000 steps
    weighs 16.7 MB of patterns alone. One block of 1000 steps weighs about 0.4 MB; calls chained
    from the last state give the whole horizon, bit for bit the same as one long call (the same
    RK4 step, evaluated in the same order).
    """
    return min(BLOCK_STEPS, horizon_steps(study))


def closed_loop(study: Study, controller: str, plant: str) -> Any:
    """The study's closed loop with *controller* around its *plant* (``"design"``/``"truth"``)."""
    from workbench.control.loop import build_closed_loop
    from workbench.plant.from_study import plant_for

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
        ``simulator``: :func:`block_steps` steps, ``(x0, d, r, on) -> (x, y, u, tip)`` with
        ``d, r, on`` rows of that length (held over each step); chain calls for longer runs
        (:func:`simulate_chained`).
    """
    from workbench.plant.from_study import plant_for
    from workbench.sim.integrators import rk4_simulator, rk4_step

    loop = closed_loop(study, controller, plant)
    dt = study.simulation.dt
    return {
        "plant_design": _renamed(plant_for(study, "design").to_casadi(), "plant_design"),
        "plant_truth": _renamed(plant_for(study, "truth").to_casadi(), "plant_truth"),
        "closed_loop": _renamed(loop.rhs, "closed_loop"),
        "rk4_step": _renamed(rk4_step(loop, dt), "rk4_step"),
        "simulator": _renamed(
            rk4_simulator(loop, dt=dt, n_steps=block_steps(study), jit=False), "simulator"
        ),
    }


def simulate_chained(
    simulator: ca.Function, x0: Any, d: Any, r: Any, on: Any
) -> dict[str, np.ndarray]:
    """Run the block *simulator* over rows ``d, r, on`` of any length by chaining calls.

    Each call starts from the last state of the previous one; the last block is padded with
    zeros and cut back (the response is causal). Returns ``x, y, u, tip`` over the whole length.
    """
    block = simulator.size2_in(1)
    rows = [np.atleast_2d(np.asarray(v, float)) for v in (d, r, on)]
    n = rows[0].shape[1]
    state = np.asarray(x0, float).reshape(-1, 1)
    parts: dict[str, list[np.ndarray]] = {k: [] for k in simulator.name_out()}
    for start in range(0, n, block):
        stop = min(n, start + block)
        args = []
        for v in rows:
            chunk = np.zeros((1, block))
            chunk[:, : stop - start] = v[:, start:stop]
            args.append(chunk)
        out = simulator.call(dict(zip(simulator.name_in(), [state, *args], strict=True)))
        for k in parts:
            parts[k].append(np.array(out[k])[:, : stop - start])
        state = parts["x"][-1][:, -1:]
    return {k: np.hstack(v) for k, v in parts.items()}


def _col(v: Any) -> np.ndarray:
    arr = np.asarray(v, float)
    return arr.reshape(-1, 1) if arr.ndim <= 1 else arr


def _dense(m: Any) -> np.ndarray:
    return np.asarray(m.toarray() if hasattr(m, "toarray") else m, float)


def export_matrices(study: Study) -> dict[str, np.ndarray]:
    """The model matrices under MATLAB-friendly names (every value a 2-D float array).

    ``M, K`` (free DOFs, clamp removed; the study's mesh, the design plant's), ``B_a, B_s``
    (columns), ``gamma_a, gamma_s``; per plant ``design_A, design_B, design_B_d, design_C,
    design_D, design_C_tip, design_omega`` and the same with ``truth_``; from the error model of
    the design plant ``theta_star`` (column), ``A_c, B_c, Bbar_c, B_1, C_c`` (eq 21 derived, see
    :mod:`workbench.control.matching`) and ``B_c_printed``; ``loop_x0``, the closed loop's
    initial state.
    """
    from workbench.beam.calibrate import effective_study
    from workbench.beam.fem import BeamModel
    from workbench.beam.modal import matrices
    from workbench.control.matching import error_model
    from workbench.plant.from_study import plant_for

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
    out["loop_x0"] = _col(closed_loop(study, "mrac_smc", "design").x0)
    return out
