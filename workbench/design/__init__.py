"""Certified re-tuning of the controller: an outer search over inner certificates.

:mod:`~workbench.design.space` (the parameters and how they map onto a study),
:mod:`~workbench.design.margin` (the strict KYP margin LMI, proven over the rationals),
:mod:`~workbench.design.bound` (the certified worst-case bound, from the certification
dispatcher), :mod:`~workbench.design.evaluate` (one candidate), :mod:`~workbench.design.search`
(differential evolution), :mod:`~workbench.design.robust` (the uncertainty box),
:mod:`~workbench.design.studyfile` (writing the redesigned study) and
:mod:`~workbench.design.retune` (``workbench design``).
"""

__all__: list[str] = []
