"""One module per claim about the paper's stability argument (see ``workbench prove``).

Each module is a claim: its ``ID``, ``EQUATION`` and ``STATEMENT``, and ``check(ctx)`` giving a
:class:`~workbench.verify.claim.Claim` from a :class:`~workbench.verify.context.ProofContext`. The
modules are the public API (``__all__`` names them, imported on first use); the order in which
``workbench prove`` runs them is :data:`workbench.verify.claims.CLAIMS`.
"""

from workbench._lazy import lazy_exports

__all__ = [
    "matching",
    "matching_as_printed",
    "a_c_hurwitz",
    "error_model",
    "control_law",
    "kyp_as_printed",
    "kyp_rel_deg_2",
    "kyp_rel_deg_2_nonstrict",
    "spr",
    "lyapunov_decrease",
    "eq27",
    "sign_rho",
    "smc_gain",
    "spr_region",
    "common_p",
]

__getattr__, __dir__ = lazy_exports(__name__, {}, submodules=__all__)
