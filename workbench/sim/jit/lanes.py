"""Several runs of a compiled scan in lockstep, every variable a SIMD vector of the runs.

``compiled_scan_lanes(...)`` is :func:`workbench.sim.jit.scan.compiled_scan` for ``lanes``
independent runs at once: the step is emitted from its SX instructions as C on GCC vectors, so
independent runs fill the pipeline while one waits on ``tanh``, and each run gets exactly the
numbers of the scalar code (library functions are called lane by lane). Returns None where the
scalar path should be used instead.
"""

from __future__ import annotations

import casadi as ca

from workbench.sim.jit import compile as jit
from workbench.sim.jit import scan

# SX operations the lane-wise emitter of compiled_scan_lanes knows, as C on vectors ``a``, ``b``
_VEC_BINARY = {ca.OP_ADD: "{a} + {b}", ca.OP_SUB: "{a} - {b}", ca.OP_MUL: "{a} * {b}"}
_VEC_BINARY[ca.OP_DIV] = "{a} / {b}"
_VEC_UNARY = {ca.OP_ASSIGN: "{a}", ca.OP_NEG: "-{a}", ca.OP_SQ: "{a} * {a}"}
_VEC_UNARY.update({ca.OP_TWICE: "2. * {a}", ca.OP_INV: "1. / {a}"})
_LANE_UNARY = {ca.OP_TANH: "tanh", ca.OP_EXP: "exp", ca.OP_SQRT: "sqrt", ca.OP_FABS: "fabs"}
_LANE_UNARY.update({ca.OP_SIN: "sin", ca.OP_COS: "cos", ca.OP_LOG: "log"})
_LANE_BINARY = {ca.OP_FMAX: "fmax", ca.OP_FMIN: "fmin", ca.OP_POW: "pow", ca.OP_CONSTPOW: "pow"}


def _c_constant(value: float) -> str:
    if value != value:
        return "NAN"
    if value in (float("inf"), -float("inf")):
        return "INFINITY" if value > 0 else "-INFINITY"
    return repr(float(value))


def _lane_step(step: ca.Function, name: str, lanes: int) -> str | None:
    """C of *step* (an SX Function) on ``lanes`` runs at once, or None for an unknown op.

    Every work variable is a GCC vector of ``lanes`` doubles; arguments and results are
    interleaved (entry ``i`` of run ``q`` at ``lanes * i + q``). Elementwise arithmetic is the
    same IEEE operation per lane as the scalar code, and library functions (``tanh``, ...) are
    called lane by lane, so every run gets the numbers of the scalar code.
    """
    body, used = [], 0
    ptr = {0: "z", 1: "p", 2: "pn"}
    for k in range(step.n_instructions()):
        op, ins, outs = (
            step.instruction_id(k),
            step.instruction_input(k),
            step.instruction_output(k),
        )
        if op == ca.OP_INPUT:
            body.append(f"  memcpy(&w{outs[0]}, {ptr[ins[0]]} + {lanes * ins[1]}, sizeof(wb_v));")
        elif op == ca.OP_OUTPUT:
            body.append(f"  memcpy(zn + {lanes * outs[1]}, &w{ins[0]}, sizeof(wb_v));")
        elif op == ca.OP_CONST:
            body.append(f"  w{outs[0]} = wb_zero + {_c_constant(step.instruction_constant(k))};")
        elif op in _VEC_BINARY:
            body.append(
                f"  w{outs[0]} = " + _VEC_BINARY[op].format(a=f"w{ins[0]}", b=f"w{ins[1]}") + ";"
            )
        elif op in _VEC_UNARY:
            body.append(f"  w{outs[0]} = " + _VEC_UNARY[op].format(a=f"w{ins[0]}") + ";")
        elif op in _LANE_UNARY:
            fn = _LANE_UNARY[op]
            body.append(f"  for (q = 0; q < {lanes}; ++q) w{outs[0]}[q] = {fn}(w{ins[0]}[q]);")
        elif op in _LANE_BINARY:
            fn, a, b = _LANE_BINARY[op], f"w{ins[0]}", f"w{ins[1]}"
            body.append(f"  for (q = 0; q < {lanes}; ++q) w{outs[0]}[q] = {fn}({a}[q], {b}[q]);")
        else:
            return None
        used = max([used, *(o + 1 for o in outs[:1] if op != ca.OP_OUTPUT)])
    decl = "".join(f"  wb_v w{i};\n" for i in range(used))
    return (
        f"typedef casadi_real wb_v __attribute__((vector_size({8 * lanes})));\n"
        f"static void {name}(const casadi_real* z, const casadi_real* p, const casadi_real* pn,\n"
        f"    casadi_real* zn) {{\n  const wb_v wb_zero = {{0}};\n  int q;\n{decl}"
        + "\n".join(body)
        + "\n  (void)q;\n}\n"
    )


_LANES_C = """
/* {name}: {lanes} runs of a scan side by side; x0: nx x {lanes}, row inputs and outputs: one
   column per run. z = init(x0, p_0); z = step(z, p_k, p_(k+1)) for k < {n}; outputs = final(z) */
static const casadi_int {name}_sp_x0[3] = {{{nx}, {lanes}, 1}};
static const casadi_int {name}_sp_row[3] = {{{n}, {lanes}, 1}};
static const casadi_int {name}_out_size[{n_out}] = {{{out_sizes}}};
{out_sparsities}
CASADI_SYMBOL_EXPORT int {name}(const casadi_real** arg, casadi_real** res, casadi_int* iw,
                                casadi_real* w, int mem) {{
  const casadi_real** a = arg + {n_in};
  casadi_real** r = res + {n_out};
  casadi_real *z = w, *zn = z + {nz} * {lanes}, *p = zn + {nz} * {lanes}, *pn = p + {m} * {lanes};
  casadi_real *zs = pn + {m} * {lanes}, *ps = zs + {nz}, *ws = ps + {m}, *t;
  casadi_int i, j, k, kn, q;
  for (q = 0; q < {lanes}; ++q) {{
    for (j = 0; j < {m}; ++j) ps[j] = arg[1 + j] ? arg[1 + j][{n} * q] : 0;
    a[0] = arg[0] ? arg[0] + {nx} * q : 0;
    a[1] = ps;
    r[0] = zs;
    if ({init}(a, r, iw, ws, 0)) return 1;
    for (i = 0; i < {nz}; ++i) z[{lanes} * i + q] = zs[i];
    for (j = 0; j < {m}; ++j) p[{lanes} * j + q] = ps[j];
  }}
  for (k = 0; k < {n}; ++k) {{
    kn = k + 1 < {n} ? k + 1 : k;
    for (j = 0; j < {m}; ++j)
      for (q = 0; q < {lanes}; ++q) pn[{lanes} * j + q] = arg[1 + j] ? arg[1 + j][{n} * q + kn] : 0;
    {step}(z, p, pn, zn);
    t = z; z = zn; zn = t;
    t = p; p = pn; pn = t;
  }}
  for (q = 0; q < {lanes}; ++q) {{
    for (i = 0; i < {nz}; ++i) zs[i] = z[{lanes} * i + q];
    a[0] = zs;
    for (i = 0; i < {n_out}; ++i) r[i] = res[i] ? res[i] + {name}_out_size[i] * q : 0;
    if ({final}(a, r, iw, ws, 0)) return 1;
  }}
  return 0;
}}
"""


def compiled_scan_lanes(
    name: str,
    init: ca.Function,
    step: ca.Function,
    final: ca.Function,
    n_steps: int,
    lanes: int,
    names_in: list[str],
    names_out: list[str],
) -> ca.Function | None:
    """:func:`compiled_scan` of ``lanes`` (a power of two) independent runs in lockstep, or None.

    The loaded Function takes ``x0`` as ``nx x lanes`` and every row input as
    ``n_steps x lanes`` (one column per run) and returns each output of ``final`` (column
    vectors) as ``size x lanes``. The step is emitted from *step*'s SX instructions with every
    variable a vector of ``lanes`` doubles (SIMD arithmetic, independent runs filling the
    pipeline while one waits on ``tanh``); each run's numbers are those of
    :func:`compiled_scan`. None (use :func:`compiled_scan`) without a compiler, for an SX
    operation the emitter does not know, or when compilation fails.
    """
    if not isinstance(lanes, int) or lanes < 1 or lanes & (lanes - 1):
        raise ValueError(f"lanes must be a power of two (a GCC vector size), got {lanes!r}")
    cc = jit.compiler()
    if cc is None:
        jit.set_status("fallback: no C compiler found")
        return None
    vec_name = f"{name}_lanes_step"
    vec = _lane_step(step, vec_name, lanes)
    dense_out = all(final.sparsity_out(i).is_dense() for i in range(final.n_out()))
    columns = all(final.size2_out(i) == 1 for i in range(final.n_out()))
    if vec is None or not (dense_out and columns and scan.scan_shapes_ok(init, step, final)):
        jit.set_status("fallback: operation not supported in lanes")
        return None
    nz, m, n_out = step.nnz_in(0), step.nnz_in(1), final.n_out()
    n_in = 1 + m
    gen = ca.CodeGenerator(f"{name}.c", {"with_header": False})
    gen.add(init)
    gen.add(final)
    out_sp = "".join(
        f"static const casadi_int {name}_sp_o{i}[3] = {{{final.size1_out(i)}, {lanes}, 1}};\n"
        for i in range(n_out)
    )
    driver = (_LANES_C + scan.C_INTERFACE).format(
        **scan.driver_fields(
            name, n_steps, init, step, final, names_in, names_out, step_name=vec_name
        ),
        lanes=lanes,
        out_sizes=", ".join(str(final.size1_out(i)) for i in range(n_out)),
        out_sparsities=out_sp,
        sz_arg=n_in + max(init.sz_arg(), final.sz_arg()),
        sz_res=n_out + max(init.sz_res(), final.sz_res()),
        sz_iw=max(init.sz_iw(), final.sz_iw()),
        sz_w=(2 * nz + 2 * m) * lanes + nz + m + max(init.sz_w(), final.sz_w()),
    )
    source = gen.dump() + "#include <string.h>\n" + vec + driver
    # 256-bit vectors where the CPU has them (AVX2 without FMA: the same roundings as SSE2;
    # measured 2.3 -> 2.0 ms a 40 s run of fig3 at 4 lanes, bit-identical results)
    extra = (*jit.LOOP_FLAGS, *(("-mavx2",) if "avx2" in jit.cpu_flags() else ()))
    loaded = jit.load_built(name, lambda: jit.library_from_source(name, source, cc, extra))
    return None if loaded is None else loaded[0]
