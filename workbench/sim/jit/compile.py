"""Compile CasADi Functions to C once, cache the shared library, load it back.

``compiled(f, derivatives=True) -> casadi.Function``: the C code of *f* (and, unless told
otherwise, of its first forward and reverse derivatives, so gradients through the compiled
function still work) is generated, hashed, compiled with the system C compiler into
``$WORKBENCH_CACHE/jit/<name>_<hash>.so`` (default ``~/.cache/beam-workbench/jit``) and loaded
with :func:`casadi.external`. A library already in the cache is reused, so the cost of the
compiler is paid once per expression and machine, and nothing is written into the current
folder. Without a working compiler (``cc`` or ``$CC``), or when compilation fails, *f* itself is
returned (CasADi's virtual machine: same answers, slower) and :func:`last_status` says why.

The cache is capped: after each new library is written, :func:`prune` deletes the least
recently used libraries (a cache hit refreshes a library's time) until the folder holds at most
``$WORKBENCH_CACHE_MAX_MB`` megabytes (default :data:`DEFAULT_CAP_MB`). A library used or
written in the last :data:`IN_USE_S` seconds is never deleted, and lookups and pruning take a
shared and an exclusive lock on ``jit/.lock`` so that a library is not deleted between being
found and being loaded (a library already loaded stays mapped after its file goes).

Building the Function to compile is itself slow for long simulators; the simulators of
:mod:`workbench.sim.integrators` therefore keep what they built, compiled or not, in
:mod:`workbench.sim.reuse`, keyed with :func:`environment`, and a reuse reports ``"cached"``;
:mod:`workbench.sim.jit.index` finds the library of a compiled simulator in the folder from
what it is built from, so that another process need not build it to find it.

``compiled_scan(name, init, step, final, n_steps, names_in, names_out)`` compiles a loop over
``n_steps`` columns of row inputs (``z = step(z, p_k, p_{k+1})``) as one C ``for`` around the
generated step (:mod:`workbench.sim.jit.lanes` has the same loop for several runs in lockstep); it
returns None (use the virtual machine) where :func:`compiled` would fall back.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import os
import shutil
import subprocess
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import casadi as ca

from workbench.errors import ParameterError

FLAGS = ("-O3", "-shared", "-fPIC", "-fno-math-errno")
_STATUS: dict[str, str] = {"status": "not used"}
CAP_ENV = "WORKBENCH_CACHE_MAX_MB"
DEFAULT_CAP_MB = 500.0
IN_USE_S = 120.0


def cache_dir() -> Path:
    """``$WORKBENCH_CACHE/jit`` or ``~/.cache/beam-workbench/jit`` (created on demand)."""
    root = os.environ.get("WORKBENCH_CACHE")
    base = Path(root) if root else Path.home() / ".cache" / "beam-workbench"
    return base / "jit"


def cache_cap_bytes() -> int:
    """The cache's size cap: ``$WORKBENCH_CACHE_MAX_MB`` megabytes, else :data:`DEFAULT_CAP_MB`."""
    raw = os.environ.get(CAP_ENV, "").strip()
    if not raw:
        return int(DEFAULT_CAP_MB * 1e6)
    try:
        value = float(raw)
    except ValueError:
        value = float("nan")
    if not (value >= 0 and value != float("inf")):
        raise ParameterError(f"{CAP_ENV} must be a number of megabytes >= 0, got {raw!r}")
    return int(value * 1e6)


@contextlib.contextmanager
def _locked(folder: Path, *, exclusive: bool) -> Iterator[None]:
    """Hold ``folder/.lock`` shared (lookups) or exclusive (pruning)."""
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / ".lock", "a+") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX if exclusive else fcntl.LOCK_SH)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def prune(folder: Path | None = None, *, cap_bytes: int | None = None) -> list[Path]:
    """Delete the least recently used libraries until *folder* fits *cap_bytes*.

    Index entries (:mod:`workbench.sim.jit.index`) whose library is gone are deleted too.

    Parameters
    ----------
    folder
        The cache folder (default :func:`cache_dir`).
    cap_bytes
        The cap (default :func:`cache_cap_bytes`).

    Returns
    -------
    list of Path
        The libraries deleted, oldest first. Libraries used or written in the last
        :data:`IN_USE_S` seconds are kept even when the folder stays above the cap.
    """
    folder = cache_dir() if folder is None else folder
    cap = cache_cap_bytes() if cap_bytes is None else cap_bytes
    if not folder.is_dir():
        return []
    removed: list[Path] = []
    with _locked(folder, exclusive=True):
        entries = []
        for lib in folder.glob("*.so"):
            with contextlib.suppress(OSError):
                st = lib.stat()
                entries.append((st.st_mtime, st.st_size, lib))
        entries.sort()
        total = sum(size for _, size, _ in entries)
        recent = time.time() - IN_USE_S
        for mtime, size, lib in entries:
            if total <= cap:
                break
            if mtime >= recent:
                continue
            with contextlib.suppress(OSError):
                lib.unlink()
                removed.append(lib)
                total -= size
        for index in folder.glob("*.key"):  # entries of workbench.sim.jit.index
            with contextlib.suppress(OSError, ValueError, KeyError, TypeError):
                if not (folder / str(json.loads(index.read_text())["library"])).is_file():
                    index.unlink()
    return removed


def compiler() -> str | None:
    """Path of the C compiler to use (``$CC``, else ``cc``, ``gcc``, ``clang``), or None."""
    for name in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


def last_status() -> str:
    """``"compiled"``, ``"cached"``, or why the fallback to the virtual machine was taken."""
    return _STATUS["status"]


def environment() -> dict[str, str | None]:
    """What a compiled build depends on besides its expression: the compiler, the library folder.

    Part of the key of :func:`workbench.sim.reuse.cached` for compiled simulators, so that a
    change of ``$CC`` or ``$WORKBENCH_CACHE`` builds (and, with a new folder, writes) anew.
    """
    return {"compiler": compiler(), "jit_folder": str(cache_dir())}


def reused(status: str) -> None:
    """Record that a compiled build made earlier (with :func:`last_status` *status*) is reused.

    A build that was compiled or loaded from the library folder is now ``"cached"``; a fallback
    keeps its reason.
    """
    _STATUS["status"] = "cached" if status in ("compiled", "cached") else status


def compiled(f: ca.Function, *, derivatives: bool = True) -> ca.Function:
    """A compiled, cached equivalent of *f* (or *f* itself when no compiler works).

    Parameters
    ----------
    f
        Any CasADi Function (SX or MX based).
    derivatives
        Also compile ``f.forward(1)`` and ``f.reverse(1)`` so the loaded Function can be
        differentiated (first order). Roughly triples the compile time of a new expression.
    """
    cc = compiler()
    if cc is None:
        _STATUS["status"] = "fallback: no C compiler found"
        return f
    library = library_of(f, derivatives=derivatives, cc=cc)
    if library is None:
        return f
    loaded = _load(f.name(), library)
    return f if loaded is None else loaded


def library_of(f: ca.Function, *, derivatives: bool, cc: str) -> Path | None:
    """The cached library of *f*'s C code (compiled with *cc* on a miss), or None on failure."""
    name = f.name()
    gen = ca.CodeGenerator(f"{name}.c", {"with_header": False})
    gen.add(f)
    if derivatives:
        gen.add(f.forward(1))
        gen.add(f.reverse(1))
    return _library(name, gen.dump(), cc)


def _load(name: str, library: Path) -> ca.Function | None:
    """The Function *name* of a compiled library, or None (and the library removed) if corrupt."""
    try:
        return ca.external(name, str(library))
    except RuntimeError as exc:  # a corrupt cache entry
        library.unlink(missing_ok=True)
        _STATUS["status"] = f"fallback: could not load the library ({exc})"[:200]
        return None


def _cpu_flags() -> set[str]:
    """The CPU's feature flags from ``/proc/cpuinfo`` (empty where there is none)."""
    try:
        with open("/proc/cpuinfo") as info:
            for line in info:
                if line.startswith("flags"):
                    return set(line.split(":", 1)[1].split())
    except OSError:
        pass
    return set()


def _library(name: str, source: str, cc: str, extra: tuple[str, ...] = ()) -> Path | None:
    """The cached shared library of C *source* (compiled on a miss), or None on failure.

    *extra* flags join :data:`FLAGS` (and the cache key, so a library built with them is
    never loaded where they were not chosen).
    """
    flags = (*FLAGS, *extra)
    key = hashlib.sha256((source + " ".join(flags) + cc).encode()).hexdigest()[:16]
    folder = cache_dir()
    library = folder / f"{name}_{key}.so"
    with _locked(folder, exclusive=False):
        if library.exists():
            with contextlib.suppress(OSError):
                os.utime(library)  # most recently used: the last to be pruned
            _STATUS["status"] = "cached"
            return library
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=folder, prefix=".build-") as tmp:
            src = Path(tmp) / f"{name}.c"
            src.write_text(source)
            out = Path(tmp) / f"{name}.so"
            subprocess.run(
                [cc, *flags, "-o", str(out), str(src), "-lm"],
                check=True,
                capture_output=True,
                timeout=300,
            )
            os.replace(out, library)
    except (OSError, subprocess.SubprocessError) as exc:
        _STATUS["status"] = f"fallback: compilation failed ({type(exc).__name__})"
        return None
    _STATUS["status"] = "compiled"
    with contextlib.suppress(OSError):
        prune(folder)
    return library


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
_C_INTERFACE = """CASADI_SYMBOL_EXPORT casadi_int {name}_n_in(void) {{ return {n_in}; }}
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


def _interface_cases(
    name: str, names_in: list[str], names_out: list[str], n_out: int
) -> dict[str, str]:
    """The ``switch`` cases of :data:`_C_INTERFACE`: input/output names and output patterns."""
    return {
        "names_in": " ".join(f'case {i}: return "{s}";' for i, s in enumerate(names_in)),
        "names_out": " ".join(f'case {i}: return "{s}";' for i, s in enumerate(names_out)),
        "out_cases": " ".join(f"case {i}: return {name}_sp_o{i};" for i in range(n_out)),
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
    cc = compiler()
    if cc is None:
        _STATUS["status"] = "fallback: no C compiler found"
        return None
    dense_out = all(final.sparsity_out(i).is_dense() for i in range(final.n_out()))
    if not (dense_out and _scan_shapes_ok(init, step, final)):
        _STATUS["status"] = "fallback: the scan's state or outputs are not dense"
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
    driver = (_SCAN_C + _C_INTERFACE).format(
        name=name,
        n=n_steps,
        m=m,
        nz=nz,
        nx=init.nnz_in(0),
        n_in=n_in,
        n_out=n_out,
        init=init.name(),
        step=step.name(),
        final=final.name(),
        out_sparsities=out_sp,
        **_interface_cases(name, names_in, names_out, n_out),
        sz_arg=n_in + max(f.sz_arg() for f in subs),
        sz_res=n_out + max(f.sz_res() for f in subs),
        sz_iw=max(f.sz_iw() for f in subs),
        sz_w=2 * nz + 2 * m + max(f.sz_w() for f in subs),
    )
    library = _library(name, gen.dump() + driver, cc)
    if library is None:
        return None
    return _load(name, library)


def _scan_shapes_ok(init: ca.Function, step: ca.Function, final: ca.Function) -> bool:
    """Dense ``z`` of the same size in and out of every part (the loops index it by nonzero)."""
    sp = step.sparsity_in(0)
    return (
        sp.is_dense()
        and step.sparsity_out(0) == sp
        and init.sparsity_out(0) == sp
        and final.sparsity_in(0) == sp
        and all(step.sparsity_in(i).is_dense() for i in (1, 2))
    )
