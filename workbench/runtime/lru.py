"""Least-recently-used eviction, shared by the caches that are capped in size.

The JIT cache (:func:`workbench.sim.jit.compile.prune`) and the persistent certificate cache
(:func:`workbench.pipeline.shared.prune`) both keep their entries' modification time as the time
of last use (a hit refreshes it) and delete the oldest entries until the folder fits its cap.
:func:`kept` is the same rule for the per-process stores in memory (the validated l1 norms'
partitions, flows and ball exponentials, the compiled storage LMIs): at most a count of entries,
a hit refreshes one, the least recently used goes first.
"""

from __future__ import annotations

import contextlib
from collections import OrderedDict
from collections.abc import Callable, Hashable, Iterable
from pathlib import Path
from typing import TypeVar

__all__ = ["evict_least_recent", "kept"]

_K = TypeVar("_K", bound=Hashable)
_V = TypeVar("_V")


def kept(store: OrderedDict[_K, _V], key: _K, make: Callable[[], _V], size: int) -> _V:
    """``store[key]``, made by *make* when absent; *store* keeps at most *size* entries, the
    least recently used (read or made) leaving first."""
    got = store.get(key)
    if got is None:
        got = make()
        store[key] = got
        while len(store) > size:
            store.popitem(last=False)
    else:
        store.move_to_end(key)
    return got


def evict_least_recent(
    entries: Iterable[Path],
    cap_bytes: int,
    *,
    keep_since: float | None = None,
    also: Callable[[Path], None] | None = None,
) -> list[Path]:
    """Delete the least recently used of *entries* until their sizes sum to at most *cap_bytes*.

    Entries used (modified) at or after *keep_since* are kept even above the cap; *also* is
    called on each deleted entry (e.g. to delete a record that belongs to it). An entry that is
    gone meanwhile, or cannot be deleted, is skipped; only deleted entries count against the
    total.

    Returns
    -------
    list of Path
        The entries deleted, oldest first.
    """
    stamped = []
    for entry in entries:
        with contextlib.suppress(OSError):  # gone meanwhile (another process pruned)
            st = entry.stat()
            stamped.append((st.st_mtime, st.st_size, entry))
    stamped.sort(key=lambda e: (e[0], e[1], str(e[2])))
    total = sum(size for _, size, _ in stamped)
    removed: list[Path] = []
    for mtime, size, entry in stamped:
        if total <= cap_bytes:
            break
        if keep_since is not None and mtime >= keep_since:
            continue
        with contextlib.suppress(OSError):
            entry.unlink()
            removed.append(entry)
            total -= size
            if also is not None:
                also(entry)
    return removed
