"""The low-order plant: Plant with its constructors on the class, user plants, plants of a study.

:mod:`~workbench.plant.model` (:class:`~workbench.plant.model.Plant`, immutable, built from modal
data or, by its classmethods, from matrices and python-control models; its transfer function),
:mod:`~workbench.plant.user` (whether a plant can serve as a study's design or truth model, and the
plant of a study's own ``[plant.design]``/``[plant.truth]`` table) and
:mod:`~workbench.plant.from_study` (the design and truth plants of a study, from the beam or the
study's table; a study with a user's plant). The dependency runs one way: ``from_study -> user ->
model``.
"""

from typing import TYPE_CHECKING

from workbench._lazy import lazy_exports

__all__ = [
    "Plant",
    "TransferFunction",
    "eigen_frequencies",
    "modal_plant",
    "statespace_to_tf",
    "check_usable",
    "markov_relative_degree",
    "plant_from_study_table",
    "PLANTS",
    "plant_for",
    "with_plant",
    "design_plant",
    "truth_plant",
    "as_plant",
]

if TYPE_CHECKING:  # for type checkers and editors; at run time names load on first use
    from workbench.plant.from_study import (
        PLANTS,
        as_plant,
        design_plant,
        plant_for,
        truth_plant,
        with_plant,
    )
    from workbench.plant.model import (
        Plant,
        TransferFunction,
        eigen_frequencies,
        modal_plant,
        statespace_to_tf,
    )
    from workbench.plant.user import check_usable, markov_relative_degree, plant_from_study_table

__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "Plant": "workbench.plant.model",
        "TransferFunction": "workbench.plant.model",
        "eigen_frequencies": "workbench.plant.model",
        "modal_plant": "workbench.plant.model",
        "statespace_to_tf": "workbench.plant.model",
        "check_usable": "workbench.plant.user",
        "markov_relative_degree": "workbench.plant.user",
        "plant_from_study_table": "workbench.plant.user",
        "PLANTS": "workbench.plant.from_study",
        "plant_for": "workbench.plant.from_study",
        "with_plant": "workbench.plant.from_study",
        "design_plant": "workbench.plant.from_study",
        "truth_plant": "workbench.plant.from_study",
        "as_plant": "workbench.plant.from_study",
    },
)
