"""Compile CasADi Functions to C once, cache the shared library, load it back.

``compiled(f, derivatives=True) -> casadi.Function``: the C code of *f* (and, unless told
otherwise, of its first reverse derivative, so gradients through the compiled function still
work) is generated, hashed, compiled with the system C compiler into
``$WORKBENCH_CACHE/jit/<name>_<hash>.so`` (default ``~/.cache/beam-workbench/jit``) and loaded
with :func:`casadi.external`. A library already in the cache is reused, so the cost of the
compiler is paid once per expression and machine, and nothing is written into the current
folder. Without a working compiler (``cc`` or ``$CC``), or when compilation fails, *f* itself is
returned (CasADi's virtual machine: same answers, slower) and :func:`last_status` says why.

The folder itself (its size cap and pruning, the lock of lookups against pruning, the per-key
build locks, the records' paths) is :mod:`workbench.sim.jit.folder`; its names are also
importable from here. A library is looked up under the folder's shared lock and a miss is
compiled under its key's build lock, so processes that miss the same library at once (the steps
of a first ``workbench run`` share their loops) compile it once, the others wait and load it
(a library already loaded stays mapped after its file goes).

Every library is verified before it is loaded: when it is written, its SHA-256, its size, its
key and what it was built with (:func:`build_id`: machine, compiler, CasADi version; also part
of the key) are recorded beside it (``<library>.sha256``, written atomically, published together
with the library under the folder's exclusive lock). A library whose record is missing or
differs, or that fails to load, is deleted and rebuilt, with one :class:`WorkbenchWarning`; a
truncated library is never handed to ``dlopen`` (that ends the process with a bus error). A
cache folder that cannot be written (read-only, full) gets the library compiled into a
temporary folder instead, with a warning; if that fails too, CasADi's virtual machine.

Building the Function to compile is itself slow for long simulators; the simulators of
:mod:`workbench.sim.integrators` therefore keep what they built, compiled or not, in
:mod:`workbench.sim.reuse`, keyed with :func:`environment`, and a reuse reports ``"cached"``;
:mod:`workbench.sim.jit.index` finds the library of a compiled simulator in the folder from
what it is built from, so that another process need not build it to find it.

The compiled loops over many steps are built on this module's compiler and cache:
:mod:`workbench.sim.jit.scan` (one run) and :mod:`workbench.sim.jit.lanes` (several runs in
lockstep).
"""

from __future__ import annotations

import atexit
import contextlib
import functools
import hashlib
import json
import os
import platform
import shutil
import subprocess
import tempfile
import warnings
from collections.abc import Callable
from pathlib import Path

import casadi as ca

from workbench.errors import WorkbenchWarning
from workbench.sim.jit.folder import (  # the folder's names, also under this module's
    CAP_ENV,
    DEFAULT_CAP_MB,
    IN_USE_S,
    LOCK_KEPT_S,
    LOCKS,
    building,
    cache_cap_bytes,
    cache_dir,
    discard,
    file_sha256,
    lock,
    prune,
    record_path,
)

__all__ = [
    "CAP_ENV",
    "DEFAULT_CAP_MB",
    "IN_USE_S",
    "LOCKS",
    "LOCK_KEPT_S",
    "build_id",
    "building",
    "cache_cap_bytes",
    "cache_dir",
    "compiled",
    "cpu_flags",
    "discard",
    "file_sha256",
    "last_status",
    "library_from_source",
    "library_of",
    "load",
    "load_built",
    "lock",
    "prune",
    "record_path",
    "set_status",
    "verify",
]

#: Flags of every library. ``-Og``: the generated simulators and their derivatives run as fast
#: as with ``-O1`` or ``-O3`` and give the same bits (IEEE arithmetic at every level: no
#: ``-ffast-math``, no FMA without ``-march``), while they compile in less CPU time, which a
#: first ``workbench run`` pays some thirty times (27 libraries). Measured with gcc 12 on the
#: paper's ``mrac_smc`` loop over 20 s (20 000 RK4 steps): with its derivatives it compiles in
#: 1.35 s against 2.02 s at ``-O1`` (3.7 s at ``-O3``), without them in 0.28 against 0.43 s;
#: a run takes 11.6 against 12.3 ms, its reverse derivative 152 against 149 ms, and the
#: outputs and the reverse derivative are equal bit for bit. ``-O0`` compiles in 0.94 s but
#: runs 1.5 to 1.7 times slower.
FLAGS = ("-Og", "-shared", "-fPIC", "-fno-math-errno")
#: Added for the loops that are run thousands of times (the lockstep lanes of Monte Carlo
#: batches, which ``-O3`` vectorises); the last ``-O`` given is the one used. The one-run scan
#: (:mod:`workbench.sim.jit.scan`: a design candidate's control effort, a batch's remainder)
#: keeps :data:`FLAGS`: measured on the paper loop's 40 s scenario, it compiles in 0.12 s of CPU
#: against 0.16-0.23 s with ``-O3`` and runs in 11.2 against 10.8 ms, the same bits, and a
#: design compiles one per candidate (about 50) and runs each a few times.
LOOP_FLAGS = ("-O3",)
_STATUS: dict[str, str] = {"status": "not used"}


def set_status(status: str) -> None:
    """Set what :func:`last_status` reports (``"compiled"``, ``"cached"``, ``"fallback: ..."``)."""
    _STATUS["status"] = status


def _warn(message: str) -> None:
    warnings.warn(message, WorkbenchWarning, stacklevel=3)


@functools.lru_cache(maxsize=8)
def build_id(cc: str) -> dict[str, str]:
    """What a library is built for besides its source: machine, compiler, CasADi version.

    Part of every library's key and of its digest record, so a cache shared with another
    machine, compiler or CasADi version never loads a library built there.
    """

    def ask(*args: str) -> str:
        try:
            out = subprocess.run([cc, *args], capture_output=True, text=True, timeout=60)
            return (out.stdout.strip().splitlines() or [""])[0]
        except (OSError, subprocess.SubprocessError):
            return ""

    return {
        "machine": platform.machine(),
        "system": platform.system(),
        "target": ask("-dumpmachine"),
        "compiler": f"{cc}: {ask('--version')}",
        "casadi": ca.CasadiMeta.version(),
    }


def verify(library: Path, cc: str | None = None) -> str | None:
    """Why *library* must not be loaded (its record is missing or differs), or None if it may.

    The key is the part of the file name after the last ``_``; *cc* (default
    :func:`compiler`) gives the :func:`build_id` it must have been built with.
    """
    cc = compiler() if cc is None else cc
    key = library.stem.rsplit("_", 1)[-1]
    try:
        record = json.loads(record_path(library).read_text())
    except FileNotFoundError:
        return "has no digest record"
    except (OSError, ValueError):
        return "has an unreadable digest record"
    if not isinstance(record, dict) or record.get("key") != key:
        return "has a digest record of another key"
    if cc is None or record.get("build") != build_id(cc):
        return "was built for another machine, compiler or CasADi version"
    try:
        size = library.stat().st_size
        if size != record.get("size"):
            return f"is {size} bytes where its record says {record.get('size')}"
        if file_sha256(library) != record.get("sha256"):
            return "does not match its recorded SHA-256"
    except OSError as exc:
        return f"cannot be read ({exc.strerror or type(exc).__name__})"
    return None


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
    set_status("cached" if status in ("compiled", "cached") else status)


def compiled(f: ca.Function, *, derivatives: bool = True) -> ca.Function:
    """A compiled, cached equivalent of *f* (or *f* itself when no compiler works).

    Parameters
    ----------
    f
        Any CasADi Function (SX or MX based).
    derivatives
        Also compile ``f.reverse(1)`` so the loaded Function can be differentiated (first
        order, by adjoint sweeps: the gradients of the worst-case searches, the only callers).
        A forward derivative is not compiled: none is taken, and where one were, CasADi would
        build it from reverse sweeps (the same values, one sweep per output). Measured on the
        paper's mrac loop over 20 000 RK4 steps: 327 kB of C compiled in 0.40 s of CPU, against
        422 kB in 0.54 s with ``f.forward(1)`` too (the minimum of five; 0.13 s without
        derivatives).
    """
    cc = compiler()
    if cc is None:
        set_status("fallback: no C compiler found")
        return f
    loaded = load_built(f.name(), lambda: library_of(f, derivatives=derivatives, cc=cc))
    return f if loaded is None else loaded[0]


def library_of(f: ca.Function, *, derivatives: bool, cc: str) -> Path | None:
    """The cached library of *f*'s C code (compiled with *cc* on a miss), or None on failure."""
    name = f.name()
    gen = ca.CodeGenerator(f"{name}.c", {"with_header": False})
    gen.add(f)
    if derivatives:
        gen.add(f.reverse(1))  # the searches' adjoint gradients; no forward (see compiled)
    return library_from_source(name, gen.dump(), cc)


def load(name: str, library: Path) -> ca.Function | None:
    """The Function *name* of a compiled library, verified first (:func:`verify`).

    A library that fails its check or does not load is deleted with one warning, and None is
    returned (the caller rebuilds it: :func:`load_built`).
    """
    problem = verify(library)
    if problem is None:
        try:
            return ca.external(name, str(library))
        except RuntimeError as exc:
            problem = f"could not be loaded ({' '.join(str(exc).split())[:120]})"
    _warn(f"JIT cache: the compiled library {library.name} {problem}; rebuilding it")
    discard(library)
    set_status(f"fallback: the library {problem}"[:200])
    return None


def load_built(name: str, make: Callable[[], Path | None]) -> tuple[ca.Function, Path] | None:
    """``(load(name, make()), that library)``, made again once if the library fails to load.

    None: use the virtual machine (*make* gave no library, or its rebuild failed too).
    """
    for _attempt in range(2):
        library = make()
        if library is None:
            return None
        loaded = load(name, library)
        if loaded is not None:
            return loaded, library
    _warn(f"JIT cache: {name} could not be rebuilt and loaded; using CasADi's virtual machine")
    return None


def cpu_flags() -> set[str]:
    """The CPU's feature flags from ``/proc/cpuinfo`` (empty where there is none)."""
    try:
        with open("/proc/cpuinfo") as info:
            for line in info:
                if line.startswith("flags"):
                    return set(line.split(":", 1)[1].split())
    except OSError:
        pass
    return set()


def library_from_source(
    name: str, source: str, cc: str, extra: tuple[str, ...] = ()
) -> Path | None:
    """The cached, verified shared library of C *source* (compiled on a miss), or None.

    *extra* flags join :data:`FLAGS` (and the key, so a library built with them is never loaded
    where they were not chosen); the key also holds :func:`build_id`. A cached library that
    fails :func:`verify` is deleted and rebuilt, with one warning. A cache folder that cannot
    be written gets the library compiled into a temporary folder (warned); None (use the VM)
    when the compiler fails.
    """
    flags = (*FLAGS, *extra)
    build = build_id(cc)
    parts = (source, " ".join(flags), cc, json.dumps(build, sort_keys=True))
    key = hashlib.sha256("\0".join(parts).encode()).hexdigest()[:16]
    folder = cache_dir()
    library = folder / f"{name}_{key}.so"
    problem = _lookup(library, cc)
    if problem is None:
        return library
    if problem != MISSING:
        _warn(f"JIT cache: the compiled library {library.name} {problem}; rebuilding it")
        discard(library)
    private = _PRIVATE.get(library.name)
    if private is not None and verify(private, cc) is None:  # built here before, elsewhere
        set_status("cached")
        return private
    with building(folder, key):
        # another process may have built it while this one waited for the key's lock
        problem = _lookup(library, cc)
        if problem is None:
            return library
        if problem != MISSING:
            discard(library)
        make = functools.partial(
            _build, filename=library.name, name=name, source=source, cc=cc, flags=flags,
            key=key, build=build,
        )  # fmt: skip
        return _compile_new(folder, library.name, make)


#: What :func:`_lookup` says of a library that is not in the folder.
MISSING = "is missing"


def _lookup(library: Path, cc: str) -> str | None:
    """None when *library* is in the folder and verified (marked most recently used, status
    ``"cached"``), else why not (:data:`MISSING`, or what :func:`verify` found)."""
    try:
        with lock(library.parent, exclusive=False):
            if not library.exists():
                return MISSING
            problem = verify(library, cc)
            if problem is None:
                with contextlib.suppress(OSError):
                    os.utime(library)  # most recently used: the last to be pruned
                set_status("cached")
            return problem
    except OSError:
        return MISSING


def _compile_new(folder: Path, filename: str, make: Callable[[Path], Path]) -> Path | None:
    """``make(folder)`` (a :func:`_build` of the missing library *filename*), else
    ``make`` into a private folder (warned), or None when the compiler fails there too."""
    try:
        built = make(folder)
    except (OSError, subprocess.SubprocessError) as exc:
        # a read-only or full folder (the compiler fails there too): a private folder
        why = getattr(exc, "strerror", None) or type(exc).__name__
        try:
            built = make(_private_dir())
        except (OSError, subprocess.SubprocessError) as again:
            set_status(f"fallback: compilation failed ({type(again).__name__})")
            if isinstance(exc, OSError):
                _warn(
                    f"JIT cache: the folder {folder} cannot be written ({why}) and compiling "
                    "elsewhere failed too; using CasADi's virtual machine"
                )
            return None
        _PRIVATE[filename] = built
        _warn(
            f"JIT cache: could not compile into the folder {folder} ({why}); "
            "compiled into a temporary folder instead"
        )
    set_status("compiled")
    if built.parent == folder:
        with contextlib.suppress(OSError):
            prune(folder)
    return built


_PRIVATE: dict[str, Path] = {}  # libraries of this process that the cache folder could not take


@functools.lru_cache(maxsize=1)
def _private_dir() -> Path:
    """A temporary folder of this process for libraries the cache folder cannot take."""
    folder = Path(tempfile.mkdtemp(prefix="workbench-jit-"))
    atexit.register(shutil.rmtree, folder, ignore_errors=True)
    return folder


def _build(
    folder: Path,
    filename: str,
    name: str,
    source: str,
    cc: str,
    flags: tuple[str, ...],
    key: str,
    build: dict[str, str],
) -> Path:
    """Compile *source* into ``folder/filename`` with its digest record; raises on failure.

    The library and the record are published together under the folder's exclusive lock (the
    record first: a crash in between leaves a record without a library, a plain miss).
    """
    folder.mkdir(parents=True, exist_ok=True)
    library = folder / filename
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
        size, digest = out.stat().st_size, file_sha256(out)
        record = {"key": key, "size": size, "sha256": digest, "build": build}
        rec = Path(tmp) / "record"
        rec.write_text(json.dumps(record, sort_keys=True))
        with lock(folder, exclusive=True):
            os.replace(rec, record_path(library))
            os.replace(out, library)
    return library
