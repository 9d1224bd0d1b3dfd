"""Study files: TOML -> typed, frozen, validated, hashed study objects.

:mod:`~workbench.study.model` (loading, validation and overrides,
:func:`~workbench.study.model.load_study`), :mod:`~workbench.study.schema`
(:class:`~workbench.study.schema.Study`, the sections assembled, and its hash),
:mod:`~workbench.study.sections` (the sections: beam, control, runs, design),
:mod:`~workbench.study.fields` (the strict base model and field types),
:mod:`~workbench.study.rules` (cross-field checks), :mod:`~workbench.study.messages` (one-line
errors naming the dotted field) and :mod:`~workbench.study.text` (the one TOML value/comment
reader-writer), :mod:`~workbench.study.reference` (the schema as documentation: every field with
its type, unit, range, default and meaning) and :mod:`~workbench.study.template` (the complete,
commented study that ``workbench new`` writes from it).
"""

from typing import TYPE_CHECKING

from workbench._lazy import lazy_exports

__all__ = [
    "DEFAULT_STUDY",
    "load_study",
    "study_from_dict",
    "with_overrides",
    "Study",
    "StudyInfo",
    "StudyModel",
    "check_study",
    "numeric_paths",
    "first_error",
    "describe_study",
    "find_study_file",
    "value_and_comment",
]

if TYPE_CHECKING:  # for type checkers and editors; at run time names load on first use
    from workbench.study.fields import StudyModel
    from workbench.study.messages import first_error
    from workbench.study.model import DEFAULT_STUDY, load_study, study_from_dict, with_overrides
    from workbench.study.rules import check_study, numeric_paths
    from workbench.study.schema import Study, StudyInfo
    from workbench.study.text import describe_study, find_study_file, value_and_comment

__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "DEFAULT_STUDY": "workbench.study.model",
        "load_study": "workbench.study.model",
        "study_from_dict": "workbench.study.model",
        "with_overrides": "workbench.study.model",
        "Study": "workbench.study.schema",
        "StudyInfo": "workbench.study.schema",
        "StudyModel": "workbench.study.fields",
        "check_study": "workbench.study.rules",
        "numeric_paths": "workbench.study.rules",
        "first_error": "workbench.study.messages",
        "describe_study": "workbench.study.text",
        "find_study_file": "workbench.study.text",
        "value_and_comment": "workbench.study.text",
    },
)
