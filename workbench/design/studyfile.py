"""Write the redesigned study: the input study's text with the new values, each commented.

The input file is found as the report finds it (:func:`workbench.study.text.find_study_file`,
by content hash); every changed key is rewritten in place, keeping the file's own comments, with a
trailing ``# design: ...`` comment saying where the value came from and what it was. Keys that
point a study at its committed redesign (``design.redesign``, ``design.result``) are dropped, so
the redesign does not refer to itself. When the file cannot be found, a complete TOML is written
from the study's fields instead (:func:`dump_toml`), with the same comments on the changed keys.
The input's opening comment block is replaced by :func:`redesign_header`: the file is a redesign
of the input study by ``workbench design``, its objective, date and git commit.

The lines are read and written by :mod:`workbench.study.text` (:func:`~workbench.study.text.
set_values`, :func:`~workbench.study.text.dump_study`, :func:`~workbench.study.text.with_header`);
this module adds what is particular to a redesign: the ``design:`` comments, the dropped keys and
the header.
"""

from __future__ import annotations

from typing import Any

from workbench.study.model import Study, study_from_dict
from workbench.study.text import dump_study, find_study_file, set_values, with_header

#: Keys that point a study at its committed redesign: not written into the redesign.
DROPPED = ("design.redesign", "design.result")


def rewrite(text: str, changes: dict[str, Any], notes: dict[str, str]) -> str:
    """*text* with each dotted key of *changes* set (in its table), commented with *notes*.

    Keys of :data:`DROPPED` are removed. A changed key missing from its table is added at the
    table's end; a missing table is appended (:func:`workbench.study.text.set_values`).
    """

    def comment(path: str, old: str | None) -> str:
        if old is None:
            return f"design: {notes.get(path, '')}"
        return f"design: {notes.get(path, 'workbench design')} (was {old})"

    return set_values(text, changes, comment, drop=DROPPED)


def dump_toml(study: Study, notes: dict[str, str]) -> str:
    """A complete TOML file of *study* (tables in field order), commented where *notes* say."""
    comments = {path: f"design: {note}" for path, note in notes.items()}
    return dump_study(study, comments, drop=DROPPED)


def redesign_header(study: Study, objective: str, ranked_by: str, meta: dict[str, Any]) -> str:
    """The opening comment of a redesign of *study*: what the file is and where it came from.

    Parameters
    ----------
    study
        The input study.
    objective, ranked_by
        The design's objective and what the Pareto points were ranked by.
    meta
        The design result's provenance (:func:`workbench.results.record.provenance`): ``created``
        and ``git_commit`` are quoted.
    """
    import textwrap

    commit = meta.get("git_commit") or "unknown"
    text = (
        f"The redesign of the study {study.name!r} (study hash {study.hash}), written by "
        f"`workbench design` on {meta.get('created', 'an unknown date')} (git commit {commit}). "
        f"Objective: {objective}, ranked by {ranked_by}. Every value the design changed carries "
        "a '# design:' comment with its old value; the design result (Pareto points, limits, "
        "robustness) is the .json file of the same name. The other comments are those of the "
        f"input study {study.name!r}."
    )
    lines = textwrap.wrap(text, width=97, break_long_words=False, break_on_hyphens=False)
    return "".join(f"# {line}\n" for line in lines)


def redesign_text(
    study: Study, changes: dict[str, Any], notes: dict[str, str], header: str | None = None
) -> str:
    """The redesigned study file's text; re-validated (a ParameterError if it does not load).

    *header* (see :func:`redesign_header`) replaces the input file's opening comment.
    """
    import tomllib

    path, exact = find_study_file(study)
    if path is not None and exact:
        text = rewrite(path.read_text(encoding="utf-8"), changes, notes)
    else:
        from workbench.study.model import with_overrides

        changed = with_overrides(study, {k: v for k, v in changes.items() if k != "study.name"})
        raw = changed.model_dump(mode="python")
        raw["study"]["name"] = changes.get("study.name", raw["study"]["name"])
        raw["design"]["redesign"] = None
        raw["design"]["result"] = None
        text = dump_toml(study_from_dict(raw), notes)
    if header is not None:
        text = with_header(text, header)
    study_from_dict(tomllib.loads(text))
    return text
