"""The solver attempts of a storage LMI of :mod:`~workbench.worstcase.certify.adaptive.dissipation`:
which CLARABEL settings are tried, in which order, and why (measured).

:class:`~workbench.worstcase.certify.adaptive.rate_solver.RateSolver` takes them from
:func:`chain` at each solve. Nothing here is part of the proof: every answer is screened in
floats and then checked exactly, whichever attempt gave it.
"""

from __future__ import annotations

import contextlib
import functools
from collections.abc import Callable, Iterator
from contextvars import ContextVar
from dataclasses import dataclass
from fractions import Fraction
from typing import Any, ParamSpec, TypeVar

import clarabel

__all__ = [
    "ATTEMPTS",
    "BALANCED",
    "DEMOTE",
    "FIRST",
    "GIVE_WAY",
    "GIVE_WAY_FIRST",
    "REFINED",
    "SOLVER_LIMITS",
    "WIDER",
    "Attempt",
    "Memory",
    "chain",
    "memory",
    "preferred",
    "remembered",
    "remembering",
]

# Iteration caps: an infeasible or ill-posed weighting otherwise costs SCS its default 1e5
# iterations (minutes); a solve that stops at the cap is just a failed proposal.
SOLVER_LIMITS: dict[str, dict[str, Any]] = {
    "CLARABEL": {"max_iter": 200},
    "SCS": {"max_iters": 5000},
}


#: The first solve: CLARABEL without its Ruiz equilibration, without iterative refinement and
#: with a static regularisation of 1e-10 instead of its default 1e-8.
#:
#: *Equilibration.* Measured on the 64 designs of ``certified_coverage``, the paper study's
#: adaptive loops (mrac and ``mrac_smc`` at dbar 0.25 to 2), the truth plant's ``mrac_smc`` and
#: the tests' tiny study: without it a storage LMI takes about 35 % fewer iterations (17.6
#: against 27.3 on the paper study's windowed storages) and the certificates 25 to 40 % less
#: time, and most bounds got tighter. On the truth plant's windowed storages, which the
#: equilibrated solve refuses as inaccurate, it is the one that solves.
#:
#: *Refinement and regularisation.* CLARABEL perturbs the diagonal of its KKT system by the
#: static regularisation and corrects each solve by iterative refinement, about 40 % of a
#: solve's time. With the perturbation a hundred times smaller the unrefined solves are
#: accurate enough: on the paper study's storage LMIs of ``mrac_smc`` at dbar 2 (one per
#: length N = 1, 8, 16) a solve takes 0.69 to 0.71 of the time and its optimum is lower by
#: 1.6e-5 to 2.0e-4 relative. Refinement off at the default 1e-8 takes 0.51 to 0.63 of the
#: time, but its optima are higher by 2.6e-5 to 1.6e-4, and four of the six paper-study bounds
#: and both truth-plant bounds below got looser; at 1e-12 the optima are lower by up to 5.1e-4
#: but a solve takes 0.83 to 0.99 of the time; at 1e-11 five of the six bounds lie between
#: those of 1e-8 and 1e-10. Measured against the settings before (equilibration off only),
#: cold, on one solver thread: the paper study's six adaptive certificates (mrac and
#: ``mrac_smc`` at dbar 0.5, 1 and 2) take 36.6 s instead of 44.1 s, and every bound is tighter
#: (mrac at dbar 2 0.460022 -> 0.459927, ``mrac_smc`` at dbar 1 0.1713142 -> 0.1713140); the
#: truth plant's ``mrac_smc`` 0.0446101 -> 0.0446047 and mrac 0.0551321 -> 0.0551279;
#: ``certified_coverage`` takes 238 s instead of 471 s (the median certificate 5.9 s instead
#: of 11.2 s, the longest 10.1 s instead of 23.4 s), all 64 certified, 61 bounds tighter (by
#: up to 1.2e-3), two looser by 6e-8 and one by 5.0e-4 (a re-centred claim on 16 windows:
#: 0.195860 against 0.195762).
#:
#: Where it fails or its answer is refused (badly conditioned storages; large weights, dbar =
#: 400 in the tests), :data:`REFINED` and then :data:`ATTEMPTS` follow, with CLARABEL's
#: defaults. Each option is given explicitly, so that the settings of an attempt are its own
#: whatever solved before it (each CLARABEL solve gets a solver object of its own:
#: :class:`~workbench.worstcase.certify.adaptive.storage_data.StorageShape`).
FIRST: tuple[float, str, dict[str, Any]] = (
    1e-9,
    "CLARABEL",
    {
        "equilibrate_enable": False,
        "iterative_refinement_enable": False,
        "static_regularization_constant": 1e-10,
    },
)
#: CLARABEL's own defaults for what :data:`FIRST` changes besides the equilibration, read from
#: CLARABEL and given explicitly, so that no solver object carries FIRST's settings into a
#: fallback.
_DEFAULTS: dict[str, Any] = {
    key: getattr(clarabel.DefaultSettings(), key) for key in FIRST[2] if key != "equilibrate_enable"
}
#: Where :data:`FIRST` fails, the same unequilibrated solve with CLARABEL's defaults (the first
#: solve before FIRST was unrefined). On badly conditioned storages the unrefined solve at the
#: small regularisation stops with a ``NumericalError`` after about three iterations. Measured
#: on the two-mode plant ``user_plant`` of ``tests/worstcase/certify/adaptive/conftest.py``
#: (the paper's controller on a plant with a second mode at 30 rad/s), where FIRST fails on
#: nearly every storage LMI: its bounds are those of the settings before, bit for bit
#: (``mrac_smc`` 0.2384334, mrac 0.3217229 at dbar 1), at 18 % more time (47.7 s against
#: 40.4 s and 30.2 s against 25.6 s, back to back, one solver thread). On the paper study, its
#: truth plant and the coverage designs it is rarely needed.
REFINED: tuple[float, str, dict[str, Any]] = (
    1e-9,
    "CLARABEL",
    {"equilibrate_enable": False, **_DEFAULTS},
)
#: Where :data:`REFINED`'s answer is refused too (its float check positive: the solver's
#: feasibility tolerance, 1e-8 relative to its own scaling, ate the 1e-9 margin), the same
#: solve at ten times the margin. Measured on the two-mode plant above, where the answers of
#: the first two violated their inequalities by 1.9e-10 to 5.4e-9 (each refused by the exact
#: check, see :data:`~workbench.worstcase.certify.adaptive.dissipation.VIOLATION`): mrac at dbar
#: 1 is certified at 0.3211157 (null before; 0.3217229 before the model kept only its reachable
#: states; 0.3216115 once :data:`BALANCED` solves more of the search's LMIs) and ``mrac_smc`` at
#: 0.2383798 (was 0.2557965). The paper study's eight adaptive certificates are the same bit for
#: bit.
WIDER: tuple[float, str, dict[str, Any]] = (
    1e-8,
    "CLARABEL",
    {"equilibrate_enable": False, **_DEFAULTS},
)
_EQUILIBRATED: dict[str, Any] = {"equilibrate_enable": True, **_DEFAULTS}
#: Where :data:`FIRST`, :data:`REFINED` and :data:`WIDER` fail or are refused: CLARABEL in the
#: balanced coordinates of :mod:`~workbench.worstcase.certify.adaptive.balance` (the answer mapped
#: back, then screened and checked in the model's own), FIRST's and REFINED's settings, REFINED's
#: at the margin 1e-7, and the equilibrated solve at 1e-7. Measured on two of the six random
#: two-mode plants of ``workbench bench --only certified_plants``, whose storage LMIs CLARABEL
#: answers in the model's coordinates with a ``NumericalError`` or with violations of 1e-9 to 1e-3
#: at every margin and setting (the controllability Gramians of all six frozen loops have
#: condition numbers of 2e7 to 2e8): in balanced coordinates it solves them (the first LMI of mrac
#: on the plant of index 4 at the margins 1e-9, 1e-7 and 1e-6, equilibrated or not: 21 to 26
#: iterations, five of the six answers passing the float screen once mapped back). The
#: equilibrated solve at 1e-7 proves what ``mrac_smc`` needs on that plant: its first LMIs that
#: every other attempt refuses (by 4e-10 to 3e-7) pass there, seven of seven tried; an
#: equilibrated solve at 1e-9 before it proved 10 of the 79 LMIs that reached it, and without it
#: that certificate takes 38 s instead of 43 s, with the same bound bit for bit. On the paper
#: study these attempts are reached by 3 of about 950 storage LMIs of its eight adaptive
#: certificates, which are the same bit for bit.
BALANCED: tuple[tuple[float, str, dict[str, Any]], ...] = (
    FIRST,
    REFINED,
    (1e-7, "CLARABEL", {"equilibrate_enable": False, **_DEFAULTS}),
    (1e-7, "CLARABEL", _EQUILIBRATED),
)
#: (relative safety margin, solver, solver options) tried in turn after the attempts above
#: until one solves; an answer of these that the float screen refuses ends the attempts.
ATTEMPTS: tuple[tuple[float, str, dict[str, Any]], ...] = (
    (1e-9, "CLARABEL", _EQUILIBRATED),
    (1e-11, "CLARABEL", _EQUILIBRATED),
    (1e-9, "SCS", {}),
)

#: The first attempts, in the model's own coordinates.
_MODEL_COORDINATES = (FIRST, REFINED, WIDER)

#: One attempt of :func:`chain`: margin, solver, options, and whether it solves in balanced
#: coordinates.
Attempt = tuple[float, str, dict[str, Any], bool]


def chain(quick: bool, balanced: bool = True) -> tuple[tuple[Attempt, ...], int]:
    """The attempts of one storage LMI, in order, and how many of them come first (an answer of
    those that the float screen refuses falls back to the next attempt; one of the later ones,
    equilibrated in the model's coordinates, ends the chain): :data:`FIRST`, :data:`REFINED`,
    :data:`WIDER`, then :data:`BALANCED` (without *balanced*: none of them, where the model has
    no balancing transformation), then :data:`ATTEMPTS`. *quick*: only the first of
    :data:`ATTEMPTS` after the others. Read at each call, so that the settings are those of this
    module when the solve runs.
    """
    soft = (
        *((a[0], a[1], a[2], False) for a in _MODEL_COORDINATES),
        *((a[0], a[1], a[2], True) for a in (BALANCED if balanced else ())),
    )
    later = tuple((a[0], a[1], a[2], False) for a in (ATTEMPTS[:1] if quick else ATTEMPTS))
    return (*soft, *later), len(soft)


def preferred(balanced: bool) -> int | None:
    """The index in :func:`chain` of REFINED's settings in balanced coordinates, where a
    :class:`Memory` begins once FIRST fails (None without *balanced*)."""
    if not balanced or REFINED not in BALANCED:
        return None
    return len(_MODEL_COORDINATES) + BALANCED.index(REFINED)


#: Batches of storage LMIs in a row, each with no answer proven before the memory's start, after
#: which a certificate's solves begin at the earliest attempt that proved one (:class:`Memory`).
DEMOTE = 2
#: The share of a batch's LMIs below which the memory's start gives way to the next attempt
#: (:meth:`Memory.learn`): at FIRST, and past it.
GIVE_WAY_FIRST = Fraction(1, 2)
GIVE_WAY = Fraction(3, 4)


@dataclass
class Memory:
    """Where one certificate's storage LMIs begin the first attempts of :func:`chain`.

    On some plants the first attempts fail on nearly every storage LMI of a certificate (on a
    random two-mode plant of ``workbench bench --only certified_plants``, FIRST failed on all
    234 of ``mrac_smc``'s, and the attempts in the model's own coordinates proved 35 of them and
    took 42 of the 100 s the attempts took); they cost their time again at every LMI. After
    :data:`DEMOTE` batches
    (:meth:`~workbench.worstcase.certify.adaptive.rate_solver.RateSolver.solve_many`) in a row
    in which no answer was proven before ``start``'s attempt, the next batches begin at the
    earliest attempt that proved one (where the first attempt, FIRST, is left: at the balanced
    REFINED solve or later, see :meth:`learn`), and the attempts before it follow after the
    others (:meth:`order`): an LMI that only those solve is still solved, and the first batch
    whose earliest proven answer comes from one of them moves ``start`` back (not before the
    balanced REFINED solve until FIRST proves again). Measured on the six random plants of
    ``workbench bench --only certified_plants``: leaving FIRST for the balanced REFINED solve
    instead of the earliest attempt that proved one takes the benchmark from 305 to 220 s (the
    median certificate 40 -> 27 s for mrac, 53 -> 36 s for ``mrac_smc``; mrac on the tests'
    two-mode plant 35 -> 17 s), every plant still certified, the bounds within 4.7e-4 relative
    (most within 3e-5), and the paper study's adaptive certificates the same bit for bit.

    Past FIRST, a start that proves fewer than three quarters of a batch's LMIs for
    :data:`DEMOTE` batches in a row gives way to the next attempt, which becomes the floor (an
    answer it fails to prove costs a solve that the next attempt makes again). Measured on
    ``mrac_smc`` on the tests' two-mode plant, where the balanced REFINED solve proved 85 of the
    217 LMIs it was tried on and the equilibrated balanced solve at 1e-7, reached through the
    two before it, 64 of 70: the memory now settles on the latter, which proves 195 of 201.

    At FIRST the bar is one half: where FIRST proves fewer than half of a batch's LMIs for
    :data:`DEMOTE` batches in a row, the start and the floor move to REFINED (FIRST then tried
    last, and its proving an answer brings the start back, as above). Without it, FIRST proving
    one LMI of a batch kept the memory at FIRST: measured on mrac on the plant of index 3 of
    ``workbench bench --only certified_plants``, FIRST proved 2 of the 28 unconstrained N=16
    LMIs, and 13.7 of the 29.3 solver-seconds went to attempts that failed or were refused before
    the one that proved. With the bar, that certificate takes 20.6 to 21.5 s instead of 35.6 to
    39.3 s on one solver thread (17.0 to 18.1 s against 20.4 to 21.2 s on two; alternated,
    twice) and its bound is tighter by 3.1e-6 relative; the other 11 certificates of that
    benchmark, the paper study's eight, the 16 of ``certified_region``, the 64 of
    ``certified_coverage`` and the design ``workbench design`` writes are the same bit for bit.
    The bar is one half rather than three quarters because at three quarters the paper study's
    ``mrac_smc`` at dbar 2 left FIRST too and its bound got looser by 1.3e-5.

    Only the order changes, never what an answer must pass. Every batch's order follows from the
    answers of the batches before it in the same certificate, so a certificate is the same
    whatever ran before it in the process (:func:`remembered` scopes a memory to one).
    """

    start: int = 0
    misses: int = 0
    earliest: int | None = None
    #: the earliest start while the first attempt proves nothing (see :meth:`learn`)
    floor: int = 0
    #: batches in a row in which ``start``'s attempt proved fewer than three quarters of the
    #: batch's LMIs (past the first attempt; at the first, fewer than half: see :meth:`learn`)
    weak: int = 0

    def order(self, soft: int) -> list[int]:
        """The indices of the first *soft* attempts in the order to try them."""
        start = self.start if self.start < soft else 0
        return [*range(start, soft), *range(start)]

    def learn(self, proved: list[int | None], soft: int, prefer: int | None = None) -> None:
        """Update from one batch: the index of the attempt that proved each answer (None: not
        proven, or proven by an attempt after the first *soft*). *prefer*: where to begin once
        the first attempt has proved nothing for :data:`DEMOTE` batches in a row (the first
        attempt in balanced coordinates after FIRST's: FIRST failing is what badly conditioned
        coordinates do, and there the balanced solves are the fast ones); from then on the start
        stays at or after it until the first attempt proves an answer again, and a start that
        proves fewer than three quarters (:data:`GIVE_WAY`) of a batch's LMIs for :data:`DEMOTE`
        batches in a row gives way to the next attempt (which becomes the floor); at the first
        attempt itself the bar is one half (:data:`GIVE_WAY_FIRST`)."""
        got = [i for i in proved if i is not None and i < soft]
        if not got:
            return
        lowest = min(got)
        if lowest == 0 and self.start == 0:  # at FIRST: does it prove at least half?
            self._held(proved, soft, GIVE_WAY_FIRST)
            return
        if lowest == 0:
            self.start, self.misses, self.earliest, self.floor, self.weak = 0, 0, None, 0, 0
            return
        if lowest <= self.start:
            start = max(lowest, self.floor)
            if start != self.start:
                self.start, self.misses, self.earliest, self.weak = start, 0, None, 0
            elif self.floor > 0:  # past the first attempt: does the start prove most LMIs?
                self._held(proved, soft, GIVE_WAY)
            else:
                self.misses, self.earliest = 0, None
            return
        self.misses += 1
        self.earliest = lowest if self.earliest is None else min(self.earliest, lowest)
        if self.misses >= DEMOTE:
            if self.start == 0 and prefer is not None and prefer < soft:
                self.floor = prefer
            self.start, self.misses, self.earliest = max(self.earliest, self.floor), 0, None
            self.weak = 0

    def _held(self, proved: list[int | None], soft: int, share: Fraction) -> None:
        """A batch that ``start``'s attempt began and proved answers in: the misses end, and
        where it proved less than *share* of the batch for :data:`DEMOTE` batches in a row the
        next attempt becomes the start and the floor (not past the last of the first *soft*)."""
        self.misses, self.earliest = 0, None
        self.weak = self.weak + 1 if proved.count(self.start) < share * len(proved) else 0
        if self.weak >= DEMOTE and self.start + 1 < soft:
            self.start = self.floor = self.start + 1
            self.weak = 0


_MEMORY: ContextVar[Memory | None] = ContextVar("storage_attempt_memory", default=None)


def memory() -> Memory | None:
    """The memory of the certificate under way (None outside :func:`remembered`)."""
    return _MEMORY.get()


@contextlib.contextmanager
def remembered() -> Iterator[Memory]:
    """A fresh :class:`Memory` for the certificate computed inside, or the one already active
    (a certificate computed inside another's shares its memory)."""
    active = _MEMORY.get()
    if active is not None:
        yield active
        return
    token = _MEMORY.set(Memory())
    try:
        yield _MEMORY.get()  # type: ignore[misc]
    finally:
        _MEMORY.reset(token)


_P = ParamSpec("_P")
_R = TypeVar("_R")


def remembering(func: Callable[_P, _R]) -> Callable[_P, _R]:
    """*func* (a certificate's search) run inside :func:`remembered`."""

    @functools.wraps(func)
    def wrapper(*args: _P.args, **kwargs: _P.kwargs) -> _R:
        with remembered():
            return func(*args, **kwargs)

    return wrapper
