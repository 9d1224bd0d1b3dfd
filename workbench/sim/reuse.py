"""Built simulators, kept per process and reused: a small LRU keyed by what they are built from.

Building a simulator is slow next to running it: ``Function.mapaccum`` over ``n`` steps costs
about 0.25 s at ``n = 40000`` on the paper's loop, and a run of the workbench builds the same
loop's simulator again and again (every scenario of a study, the sweep's points, the redesign's
comparisons), each time from a freshly built :class:`~workbench.control.loop.ClosedLoop`.

``cached(kind, loop, build, **params) -> value``
    ``build()`` on a miss, else the value built before under the same key. The key is *kind* (which
    builder: ``"rk4"``, ``"cvodes"``, ...), :func:`loop_key` of *loop* (a SHA-256 of its serialised
    right-hand side, so two separately built but identical loops share an entry and a loop that
    differs in any bit of any constant does not) and every other input of the build, passed as
    *params* (``dt``, ``n_steps``, the integrator's options, and for compiled builds the compiler
    and library folder of :func:`workbench.sim.jit.compile.environment`). Floats are keyed by their
    exact value.

The cache holds at most :data:`MAX_ENTRIES` values and drops the least recently used first. It lives
in the process: a process forked from one that holds entries (the pools of
:mod:`workbench.runtime.executors`, the steps of ``workbench run``) starts with a copy of them,
which is safe because a CasADi Function is not changed by evaluating it (a compiled one stays mapped
in the child); the lock is made anew in every child (:func:`os.register_at_fork`), so a fork taken
while another thread held it cannot leave the child waiting for it. Processes do not share entries
(compiled simulators are also found across processes, by :mod:`workbench.sim.jit.index`).
:func:`uncached` switches both off within a ``with`` block (every call builds afresh, nothing is
stored; a compiled library is still found by its C code) and :func:`stats` counts hits and misses.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import threading
from collections import OrderedDict
from collections.abc import Callable, Iterator
from typing import Any, TypeVar

from workbench.control.loop import ClosedLoop

#: Most simulators kept per process (each is small: the step and the ``mapaccum`` node, well
#: under a megabyte for the paper's 40 s loops; a run's step needs at most about a dozen).
MAX_ENTRIES = 32

T = TypeVar("T")

_ENTRIES: OrderedDict[tuple[Any, ...], Any] = OrderedDict()
_STATE: dict[str, Any] = {"enabled": True, "hits": 0, "misses": 0, "lock": threading.Lock()}


def _new_lock() -> None:
    _STATE["lock"] = threading.Lock()


os.register_at_fork(after_in_child=_new_lock)


def loop_key(loop: ClosedLoop) -> str:
    """SHA-256 of the loop's serialised right-hand side and its number of states.

    CasADi's serialisation holds the whole expression graph with every constant in binary, so
    the key changes with any parameter of the loop, and only with one.
    """
    digest = hashlib.sha256(loop.rhs.serialize().encode())
    digest.update(f"|{loop.n_states}".encode())
    return digest.hexdigest()


def _exact(value: Any) -> Any:
    """*value* as part of a key: floats by their exact value (``float.hex``)."""
    if isinstance(value, float):
        return ("float", value.hex())
    return value


def key(kind: str, loop: ClosedLoop, **params: Any) -> tuple[Any, ...]:
    """The cache key of a build: *kind*, :func:`loop_key` and the sorted *params*."""
    return (kind, loop_key(loop), *sorted((k, _exact(v)) for k, v in params.items()))


def cached(kind: str, loop: ClosedLoop, build: Callable[[], T], **params: Any) -> T:
    """The value of ``build()`` for this key, built now on a miss; see the module docstring.

    Parameters
    ----------
    kind
        Which builder (part of the key).
    loop
        The closed loop the value is built from.
    build
        Builds the value from *loop* and *params* alone.
    **params
        Every other input of *build* (part of the key; floats by exact value).
    """
    if not _STATE["enabled"]:
        return build()
    k = key(kind, loop, **params)
    with _STATE["lock"]:
        if k in _ENTRIES:
            _ENTRIES.move_to_end(k)
            _STATE["hits"] += 1
            value: T = _ENTRIES[k]
            return value
        _STATE["misses"] += 1
    value = build()  # outside the lock: a build may take seconds
    with _STATE["lock"]:
        _ENTRIES[k] = value
        _ENTRIES.move_to_end(k)
        while len(_ENTRIES) > MAX_ENTRIES:
            _ENTRIES.popitem(last=False)
    return value


def enabled() -> bool:
    """False within :func:`uncached` (then nothing built before is looked up anywhere)."""
    return bool(_STATE["enabled"])


def clear() -> None:
    """Forget every entry and reset the counts."""
    with _STATE["lock"]:
        _ENTRIES.clear()
        _STATE["hits"] = _STATE["misses"] = 0


def stats() -> dict[str, int]:
    """``{"hits", "misses", "entries"}`` of this process since the last :func:`clear`."""
    with _STATE["lock"]:
        return {"hits": _STATE["hits"], "misses": _STATE["misses"], "entries": len(_ENTRIES)}


@contextlib.contextmanager
def uncached() -> Iterator[None]:
    """Within the block every :func:`cached` call builds afresh and stores nothing.

    Builders that look up what other processes built (:mod:`workbench.sim.jit.index`) check
    :func:`enabled` and do not either.
    """
    before = _STATE["enabled"]
    _STATE["enabled"] = False
    try:
        yield
    finally:
        _STATE["enabled"] = before
