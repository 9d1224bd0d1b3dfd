"""Every claim of :mod:`workbench.proofs` on one study, as a Result (``workbench prove``).

Each claim is a module of the :mod:`workbench.proofs` package (listed in :data:`CLAIMS`) with
``ID``, ``EQUATION``, ``STATEMENT`` and ``check(ctx)``; they share one
:class:`~workbench.verify.context.ProofContext`, so LMIs and simulations run once.
"""

from __future__ import annotations

import importlib
import time

from workbench.results.record import Result
from workbench.study.model import Study
from workbench.verify.claim import VERDICTS, Claim
from workbench.verify.context import ProofContext

CLAIMS: tuple[str, ...] = (
    "workbench.proofs.matching",
    "workbench.proofs.matching_as_printed",
    "workbench.proofs.a_c_hurwitz",
    "workbench.proofs.error_model",
    "workbench.proofs.control_law",
    "workbench.proofs.kyp_as_printed",
    "workbench.proofs.kyp_rel_deg_2",
    "workbench.proofs.kyp_rel_deg_2_nonstrict",
    "workbench.proofs.spr",
    "workbench.proofs.lyapunov_decrease",
    "workbench.proofs.eq27",
    "workbench.proofs.sign_rho",
    "workbench.proofs.smc_gain",
    "workbench.proofs.spr_region",
    "workbench.proofs.common_p",
)


def prove(
    study: Study, *, only: tuple[str, ...] | None = None, ctx: ProofContext | None = None
) -> list[Claim]:
    """Run the claims (all, or the modules named in ``only``) and return their records.

    Parameters
    ----------
    study : Study
        The study whose design plant and MRAC design are checked.
    only : tuple of str, optional
        Module names from :data:`CLAIMS` to run.
    ctx : ProofContext, optional
        A context to reuse (its ``arrays`` collect what claims want saved).

    Returns
    -------
    list of Claim
        One :class:`~workbench.verify.claim.Claim` per claim, timed (``wall_s``).

    Examples
    --------
    >>> import workbench as wb
    >>> [c] = wb.prove(wb.load_study(), only=("workbench.proofs.spr",))
    >>> c.id, c.verdict, round(c.margin, 12)
    ('spr', 'fails', 0.0)
    """
    ctx = ctx if ctx is not None else ProofContext(study)
    out = []
    for name in only or CLAIMS:
        t0 = time.perf_counter()
        record: Claim = importlib.import_module(name).check(ctx)
        out.append(record.timed(time.perf_counter() - t0))
    return out


def check_claims(*, study: Study) -> Result:
    """Run every claim; the Result's data is ``{"claims": [...], "summary": {...}, ...}``."""
    t0 = time.perf_counter()
    ctx = ProofContext(study)
    claims = prove(study, ctx=ctx)
    summary = {v: sum(1 for c in claims if c.verdict == v) for v in VERDICTS}
    return Result.create(
        "prove",
        {
            "claims": [c.to_dict() for c in claims],
            "summary": summary,
            "wall_s": time.perf_counter() - t0,
            "tolerances": {"transfer_functions": 1e-8, "trajectories": 1e-8, "lmi_recheck": 1e-7},
        },
        study_name=study.name,
        study_hash=study.hash,
        arrays=ctx.arrays,
    )
