"""Compiled libraries found by what their Function is built from, without building it again.

:func:`workbench.sim.jit.compile.compiled` finds a library by the hash of the C code of a Function,
so the Function must be built before the library can be found, and building the RK4 ``mapaccum`` of
a long simulation (about 0.3 s at 40000 steps) costs more than loading the library or running it.
Within one process :mod:`workbench.sim.reuse` keeps what was built; across the processes of a run
(the steps of ``workbench run`` are forked processes, one per step) and across runs this index does:

``compiled_known(name, key, build, *, derivatives=True) -> casadi.Function``
    ``compiled(build(), derivatives=derivatives)``, except that when the library folder holds
    an index entry for *key* whose library is still there, that library is loaded and *build*
    is not called. *key* must determine ``build()`` completely (the caller's inputs and the
    version of the code that builds it); the entry's own digest adds the compiler, its flags,
    :func:`~workbench.sim.jit.compile.build_id` and *derivatives*. The library an entry names
    is verified before it is loaded (:func:`~workbench.sim.jit.compile.load`) and rebuilt when
    damaged. The entry, ``<name>_<digest>.key`` beside the
    libraries, is a small JSON file naming the library and its Function; it is written
    atomically after a library has been compiled (or found) and loaded, read under the
    folder's shared lock (which also marks the library as used, so pruning keeps it), and
    ignored when unreadable, when its digest differs, or when its library is gone
    (:func:`workbench.sim.jit.compile.prune` deletes such entries). A miss is built under the
    entry's own build lock (:func:`~workbench.sim.jit.compile.building`), so processes that miss
    the same entry at once build the Function once: the others wait and load what it indexed.
    Without a compiler *build()* is returned, as :func:`~workbench.sim.jit.compile.compiled`
    would.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import tempfile
import warnings
from collections.abc import Callable
from pathlib import Path

import casadi as ca

from workbench.errors import WorkbenchWarning
from workbench.sim.jit import compile as jit


def digest(key: str, derivatives: bool, cc: str) -> str:
    """SHA-256 of *key* and what else the library depends on (compiler, flags, CasADi)."""
    build = json.dumps(jit.build_id(cc), sort_keys=True)  # machine, compiler, CasADi
    parts = (key, f"derivatives={derivatives}", cc, " ".join(jit.FLAGS), build)
    return hashlib.sha256("\0".join(parts).encode()).hexdigest()


def index_path(name: str, full_digest: str) -> Path:
    """Where the index entry of Function *name* with :func:`digest` *full_digest* lives."""
    return jit.cache_dir() / f"{name}_{full_digest[:16]}.key"


def _known(index: Path, full_digest: str, *, warn: bool = True) -> tuple[Path, str] | None:
    """The library and Function name of a valid entry at *index* (refreshed), or None (with a
    warning for a damaged entry, unless not *warn*)."""
    folder = index.parent
    if not index.is_file():
        return None
    with jit.lock(folder, exclusive=False):
        try:
            entry = json.loads(index.read_text())
            library = folder / str(entry["library"])
            function = str(entry["function"])
            if entry["digest"] != full_digest or not library.is_file():
                return None
        except OSError:
            return None
        except (ValueError, KeyError, TypeError):
            if not warn:
                return None
            warnings.warn(
                f"JIT cache: the index entry {index.name} is damaged; rebuilding it",
                WorkbenchWarning,
                stacklevel=3,
            )
            return None
        with contextlib.suppress(OSError):  # (a read-only folder: nothing prunes it)
            os.utime(library)  # most recently used: pruning keeps it
    return library, function


def _write(index: Path, full_digest: str, library: Path, function: str) -> None:
    """Write the entry atomically (a reader sees the old file or the new one, never half)."""
    text = json.dumps({"digest": full_digest, "library": library.name, "function": function})
    with contextlib.suppress(OSError):
        fd, tmp = tempfile.mkstemp(dir=index.parent, prefix=".key-")
        with os.fdopen(fd, "w") as handle:
            handle.write(text)
        os.replace(tmp, index)


def compiled_known(
    name: str, key: str, build: Callable[[], ca.Function], *, derivatives: bool = True
) -> ca.Function:
    """The compiled Function for *key*, built only when no library is indexed; see above.

    Parameters
    ----------
    name
        Name of the Function *build* returns (names the index entry).
    key
        Everything ``build()`` depends on, as a string.
    build
        Builds the Function to compile.
    derivatives
        As for :func:`workbench.sim.jit.compile.compiled`.
    """
    cc = jit.compiler()
    if cc is None:
        jit.set_status("fallback: no C compiler found")
        return build()
    full = digest(key, derivatives, cc)
    index = index_path(name, full)
    loaded = _load_known(index, full)
    if loaded is not None:
        return loaded
    with jit.building(index.parent, f"index-{full[:16]}"):
        # another process may have built and indexed it while this one waited (a damaged
        # entry was warned about above)
        loaded = _load_known(index, full, warn=False)
        return (
            loaded if loaded is not None else _build_and_index(index, full, build, derivatives, cc)
        )


def _load_known(index: Path, full_digest: str, *, warn: bool = True) -> ca.Function | None:
    """The library of a valid entry at *index*, loaded (status ``"cached"``), or None."""
    known = _known(index, full_digest, warn=warn)
    if known is not None:
        loaded = jit.load(known[1], known[0])  # verified first; a damaged one is rebuilt
        if loaded is not None:
            jit.set_status("cached")
            return loaded
    return None


def _build_and_index(
    index: Path, full: str, build: Callable[[], ca.Function], derivatives: bool, cc: str
) -> ca.Function:
    """``build()`` compiled (or found by its C code), and its entry written at *index*."""
    f = build()
    got = jit.load_built(f.name(), lambda: jit.library_of(f, derivatives=derivatives, cc=cc))
    if got is None:
        return f
    loaded, library = got
    _write(index, full, library, f.name())
    return loaded
