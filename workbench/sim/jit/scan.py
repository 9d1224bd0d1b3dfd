"""A compiled loop over many steps of one run: ``compiled_scan``.

``compiled_scan(name, init, step, final, n_steps, names_in, names_out)`` compiles a loop over
``n_steps`` columns of row inputs (``z = step(z, p_k, p_{k+1})``) as one C ``for`` around the
generated step, with the compiler, flags (:data:`~workbench.sim.jit.compile.FLAGS`) and
verified cache of :mod:`workbench.sim.jit.compile` (:mod:`workbench.sim.jit.lanes` has the
same loop for several runs in lockstep, with ``-O3``, and shares
:data:`C_INTERFACE`, :func:`driver_fields` and :func:`scan_shapes_ok`). It returns None (use
the virtual machine) where :func:`~workbench.sim.jit.compile.compiled` would fall back.
"""

from __future__ import annotations

import casadi as ca

from workbench.sim.jit import compile as jit

__all__ = ["C_INTERFACE", "compiled_scan", "driver_fields", "interface_cases", "scan_shapes_ok"]

_SCAN_C = """
/* {name}: z = init(x0, p_0); z = step(z, p_k, p_(k+1)) for k < {n} (p_n = p_(n-1));
   outputs = final(z), where p_k is column k of the {m} row inputs */
static const casadi_int {name}_sp_x0[3] = {{{nx}, 1, 1}};
static const casadi_int {name}_sp_row[3] = {{1, {n}, 1}};
{out_sparsities}
CASADI_SYMBOL_EXPORT int {name}(const casadi_real** arg, casadi_real** res, casadi_int* iw,
                                casadi_real* w, int mem) {{
  const casadi_real** a = arg + {n_in};
  casadi_real** r = res + {n_out};
  casadi_real *z = w, *zn = w + {nz}, *p = w + 2 * {nz}, *pn = p + {m}, *ws = pn + {m}, *t;
  casadi_int i, k, kn;
  for (i = 0; i < {m}; ++i) p[i] = arg[1 + i] ? arg[1 + i][0] : 0;
  a[0] = arg[0];
  a[1] = p;
  r[0] = z;
  if ({init}(a, r, iw, ws, 0)) return 1;
  for (k = 0; k < {n}; ++k) {{
    kn = k + 1 < {n} ? k + 1 : k;
    for (i = 0; i < {m}; ++i) pn[i] = arg[1 + i] ? arg[1 + i][kn] : 0;
    a[0] = z;
    a[1] = p;
    a[2] = pn;
    r[0] = zn;
    if ({step}(a, r, iw, ws, 0)) return 1;
    t = z; z = zn; zn = t;
    t = p; p = pn; pn = t;
  }}
  a[0] = z;
  for (i = 0; i < {n_out}; ++i) r[i] = res[i];
  return {final}(a, r, iw, ws, 0);
}}
"""


# the metadata functions casadi.external looks up, shared by the scan drivers
C_INTERFACE = """CASADI_SYMBOL_EXPORT casadi_int {name}_n_in(void) {{ return {n_in}; }}
CASADI_SYMBOL_EXPORT casadi_int {name}_n_out(void) {{ return {n_out}; }}
CASADI_SYMBOL_EXPORT const char* {name}_name_in(casadi_int i) {{
  switch (i) {{ {names_in} default: return 0; }}
}}
CASADI_SYMBOL_EXPORT const char* {name}_name_out(casadi_int i) {{
  switch (i) {{ {names_out} default: return 0; }}
}}
CASADI_SYMBOL_EXPORT const casadi_int* {name}_sparsity_in(casadi_int i) {{
  return i == 0 ? {name}_sp_x0 : i < {n_in} ? {name}_sp_row : 0;
}}
CASADI_SYMBOL_EXPORT const casadi_int* {name}_sparsity_out(casadi_int i) {{
  switch (i) {{ {out_cases} default: return 0; }}
}}
CASADI_SYMBOL_EXPORT int {name}_work(casadi_int* sz_arg, casadi_int* sz_res, casadi_int* sz_iw,
                                     casadi_int* sz_w) {{
  if (sz_arg) *sz_arg = {sz_arg};
  if (sz_res) *sz_res = {sz_res};
  if (sz_iw) *sz_iw = {sz_iw};
  if (sz_w) *sz_w = {sz_w};
  return 0;
}}
"""


def interface_cases(
    name: str, names_in: list[str], names_out: list[str], n_out: int
) -> dict[str, str]:
    """The ``switch`` cases of :data:`C_INTERFACE`: input/output names and output patterns."""
    return {
        "names_in": " ".join(f'case {i}: return "{s}";' for i, s in enumerate(names_in)),
        "names_out": " ".join(f'case {i}: return "{s}";' for i, s in enumerate(names_out)),
        "out_cases": " ".join(f"case {i}: return {name}_sp_o{i};" for i in range(n_out)),
    }


def driver_fields(
    name: str,
    n_steps: int,
    init: ca.Function,
    step: ca.Function,
    final: ca.Function,
    names_in: list[str],
    names_out: list[str],
    *,
    step_name: str | None = None,
) -> dict[str, object]:
    """The format fields the C drivers of one run and of lockstep lanes
    (:mod:`workbench.sim.jit.lanes`) share: sizes, part names and :func:`interface_cases`;
    *step_name* names the step function the driver calls (default *step*'s)."""
    nz, m, n_out = step.nnz_in(0), step.nnz_in(1), final.n_out()
    return {
        "name": name,
        "n": n_steps,
        "m": m,
        "nz": nz,
        "nx": init.nnz_in(0),
        "n_in": 1 + m,
        "n_out": n_out,
        "init": init.name(),
        "step": step.name() if step_name is None else step_name,
        "final": final.name(),
        **interface_cases(name, names_in, names_out, n_out),
    }


def compiled_scan(
    name: str,
    init: ca.Function,
    step: ca.Function,
    final: ca.Function,
    n_steps: int,
    names_in: list[str],
    names_out: list[str],
) -> ca.Function | None:
    """A compiled loop over ``n_steps`` columns of row inputs, or None (use the VM instead).

    The loaded Function maps ``(x0, row_1, ..., row_m)`` (``x0`` dense column, rows
    ``1 x n_steps``) to the outputs of ``final(z)``, with ``z = init(x0, p_0)`` and then
    ``z = step(z, p_k, p_{k+1})`` for every step ``k`` (``p_k``: column ``k`` of the rows, the
    last step sees its own column as the next one). The same loop as a ``mapaccum``, without its
    per-step copies of the history: one C ``for`` around the generated body of *step*.
    """
    cc = jit.compiler()
    if cc is None:
        jit.set_status("fallback: no C compiler found")
        return None
    dense_out = all(final.sparsity_out(i).is_dense() for i in range(final.n_out()))
    if not (dense_out and scan_shapes_ok(init, step, final)):
        jit.set_status("fallback: the scan's state or outputs are not dense")
        return None
    nz, m = step.nnz_in(0), step.nnz_in(1)
    n_in, n_out = 1 + m, final.n_out()
    subs = (init, step, final)
    gen = ca.CodeGenerator(f"{name}.c", {"with_header": False})
    for sub in subs:
        gen.add(sub)
    out_sp = "".join(
        f"static const casadi_int {name}_sp_o{i}[3] = {{{final.size1_out(i)}, "
        f"{final.size2_out(i)}, 1}};\n"
        for i in range(n_out)
    )
    driver = (_SCAN_C + C_INTERFACE).format(
        **driver_fields(name, n_steps, init, step, final, names_in, names_out),
        out_sparsities=out_sp,
        sz_arg=n_in + max(f.sz_arg() for f in subs),
        sz_res=n_out + max(f.sz_res() for f in subs),
        sz_iw=max(f.sz_iw() for f in subs),
        sz_w=2 * nz + 2 * m + max(f.sz_w() for f in subs),
    )
    source = gen.dump() + driver
    loaded = jit.load_built(name, lambda: jit.library_from_source(name, source, cc))
    return None if loaded is None else loaded[0]


def scan_shapes_ok(init: ca.Function, step: ca.Function, final: ca.Function) -> bool:
    """Dense ``z`` of the same size in and out of every part (the loops index it by nonzero)."""
    sp = step.sparsity_in(0)
    return (
        sp.is_dense()
        and step.sparsity_out(0) == sp
        and init.sparsity_out(0) == sp
        and final.sparsity_in(0) == sp
        and all(step.sparsity_in(i).is_dense() for i in (1, 2))
    )
