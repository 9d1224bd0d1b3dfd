"""Compile CasADi Functions to C once, cache the shared library, load it back.

``compiled(f, derivatives=True) -> casadi.Function``: the C code of *f* (and, unless told
otherwise, of its first forward and reverse derivatives, so gradients through the compiled
function still work) is generated, hashed, compiled with the system C compiler into
``$WORKBENCH_CACHE/jit/<name>_<hash>.so`` (default ``~/.cache/beam-workbench/jit``) and loaded
with :func:`casadi.external`. A library already in the cache is reused, so the cost of the
compiler is paid once per expression and machine, and nothing is written into the current
folder. Without a working compiler (``cc`` or ``$CC``), or when compilation fails, *f* itself is
returned (CasADi's virtual machine: same answers, slower) and :func:`last_status` says why.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca

FLAGS = ("-O3", "-shared", "-fPIC", "-fno-math-errno")
_STATUS: dict[str, str] = {"status": "not used"}


def cache_dir() -> Path:
    """``$WORKBENCH_CACHE/jit`` or ``~/.cache/beam-workbench/jit`` (created on demand)."""
    root = os.environ.get("WORKBENCH_CACHE")
    base = Path(root) if root else Path.home() / ".cache" / "beam-workbench"
    return base / "jit"


def compiler() -> str | None:
    """Path of the C compiler to use (``$CC``, else ``cc``, ``gcc``, ``clang``), or None."""
    for name in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


def last_status() -> str:
    """``"compiled"``, ``"cached"``, or why the fallback to the virtual machine was taken."""
    return _STATUS["status"]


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
    name = f.name()
    gen = ca.CodeGenerator(f"{name}.c", {"with_header": False})
    gen.add(f)
    if derivatives:
        gen.add(f.forward(1))
        gen.add(f.reverse(1))
    source = gen.dump()
    key = hashlib.sha256((source + " ".join(FLAGS) + cc).encode()).hexdigest()[:16]
    folder = cache_dir()
    library = folder / f"{name}_{key}.so"
    if library.exists():
        _STATUS["status"] = "cached"
    else:
        try:
            folder.mkdir(parents=True, exist_ok=True)
            with tempfile.TemporaryDirectory(dir=folder, prefix=".build-") as tmp:
                src = Path(tmp) / f"{name}.c"
                src.write_text(source)
                out = Path(tmp) / f"{name}.so"
                subprocess.run(
                    [cc, *FLAGS, "-o", str(out), str(src), "-lm"],
                    check=True,
                    capture_output=True,
                    timeout=300,
                )
                os.replace(out, library)
        except (OSError, subprocess.SubprocessError) as exc:
            _STATUS["status"] = f"fallback: compilation failed ({type(exc).__name__})"
            return f
        _STATUS["status"] = "compiled"
    try:
        return ca.external(name, str(library))
    except RuntimeError as exc:  # a corrupt cache entry
        library.unlink(missing_ok=True)
        _STATUS["status"] = f"fallback: could not load the library ({exc})"[:200]
        return f
