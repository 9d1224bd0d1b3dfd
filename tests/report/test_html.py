"""The HTML report: well-formed, self-contained, every section present with its content."""

from __future__ import annotations

import re
from html.parser import HTMLParser

from workbench.report.context import SECTIONS

VOID = {"meta", "img", "br", "hr", "link", "input", "source", "wbr", "col", "area", "base"}


class _Tree(HTMLParser):
    """Collects ids, links, images and tag-balance problems of a page."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.stack: list[str] = []
        self.problems: list[str] = []
        self.ids: list[str] = []
        self.hrefs: list[str] = []
        self.srcs: list[str] = []
        self.tags: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = dict(attrs)
        self.tags.append(tag)
        if a.get("id"):
            self.ids.append(str(a["id"]))
        if tag == "a" and a.get("href"):
            self.hrefs.append(str(a["href"]))
        if a.get("src"):
            self.srcs.append(str(a["src"]))
        if tag not in VOID:
            self.stack.append(tag)

    def handle_endtag(self, tag: str) -> None:
        if tag in VOID:
            return
        if not self.stack or self.stack[-1] != tag:
            self.problems.append(f"</{tag}> closes {self.stack[-1:] or 'nothing'}")
            if tag in self.stack:
                while self.stack and self.stack.pop() != tag:
                    pass
            return
        self.stack.pop()


def _parse(html: str) -> _Tree:
    tree = _Tree()
    tree.feed(html)
    tree.close()
    return tree


def test_html_is_well_formed_and_holds_every_section(rendered) -> None:
    html = rendered.paths.html.read_text()
    tree = _parse(html)
    assert tree.problems == [] and tree.stack == []
    assert html.lstrip().lower().startswith("<!doctype html>")
    for anchor, _title in SECTIONS:
        assert anchor in tree.ids, anchor
        assert f'href="#{anchor}"' in html  # table of contents
    assert len(tree.ids) == len(set(tree.ids)), "duplicate ids"
    for href in tree.hrefs:
        assert href.startswith("#") and href[1:] in tree.ids, href


def test_html_is_self_contained(rendered) -> None:
    html = rendered.paths.html.read_text()
    tree = _parse(html)
    assert "link" not in tree.tags and "script" not in tree.tags
    assert tree.srcs and all(s.startswith("data:image/") for s in tree.srcs)
    assert not re.search(r"url\((?!#)", html), "no external resources in CSS"
    assert 'name="viewport"' in html


def test_html_shows_table3_claims_choices_and_missing_steps(rendered, claim_ids) -> None:
    html = rendered.paths.html.read_text()
    for value in ("9.5663", "60.085", "170.17", "7.6051", "47.672", "133.69", "9.6101"):
        assert value in html, value
    for cid in claim_ids:
        assert f'id="claim-{cid}"' in html, cid
    assert "CHOICE" not in html and "1 % modal damping in every mode" in html
    assert "not available in this build" in html  # the export step whose module is absent
    assert "integrator blew up in fig3" in html  # the failed scenario, with its message
    assert "Figure not shown" in html  # the worst-case figure module is absent in the fakes
    assert "eq 21" in html and "derived block differs" in html  # a step's discrepancy
    assert "kyp-as-printed fails" in html  # a failed claim is a discrepancy too
    assert rendered.study.hash in html


def test_modal_section_shows_the_mesh_convergence_of_the_truth_plant(rendered) -> None:
    html = rendered.paths.html.read_text()
    section = html.split('id="mesh-convergence"', 1)[1].split("</table>", 1)[0]
    assert "18.6972" in section and "7.4e-04" in section and "18.7111" in section
    assert "by less than 0.1 %" in html


def test_summary_counts_each_outcome(rendered) -> None:
    html = rendered.paths.html.read_text()
    summary = html.split('id="summary"', 1)[1].split('id="parameters"', 1)[0]
    assert summary.count("b-contradicted") >= 2  # Table III and kyp-as-printed
    assert "b-reproduced" in summary and "b-inconclusive" in summary
    assert "Scenario fig3" in summary  # listed among the steps without results


def test_report_flags_results_of_an_older_study(rendered, tmp_path) -> None:
    from workbench.report.render import render_html

    html = render_html(rendered.paths, current_hash="0000000000000000")
    assert "The study has changed since these results were computed" in html
    assert "has changed since" not in rendered.paths.html.read_text()


def test_a_section_of_unexpected_shape_does_not_take_the_report_down(rendered, monkeypatch):
    from workbench.report import verification
    from workbench.report.render import render_html

    monkeypatch.setattr(verification, "proofs", lambda run: {"available": True})  # no claims
    html = render_html(rendered.paths)
    assert "could not show this section" in html
    assert 'id="summary"' in html and "9.5663" not in html.split('id="modal"')[0]


def test_a_builder_that_raises_shows_its_error_in_place(rendered, monkeypatch):
    from workbench.report import modal
    from workbench.report.render import render_html

    def broken(run):
        raise KeyError("bare")

    monkeypatch.setattr(modal, "modal", broken)
    html = render_html(rendered.paths)
    assert "This section could not be rendered: KeyError" in html
    assert 'id="claim-spr"' in html  # the other sections are still there


def test_certified_bounds_section_shows_brackets_claim_and_region(rendered) -> None:
    html = rendered.paths.html.read_text()
    section = html.split('id="worstcase-bounds"', 1)[1].split('id="worstcase-studies"', 1)[0]
    assert "small-gain" in section and "validated-l1" in section
    assert "0.17038" in section and "97.83 %" in section  # fixed_smc found / bound
    assert "weakly SPR: Q has a zero eigenvalue" in section  # why mrac has none
    assert "<strong>not certified</strong>" in section
    assert section.count("<img") == 2  # the bracket chart and the certified region
    summary = html.split('id="summary"', 1)[1].split('id="parameters"', 1)[0]
    assert "lowers the worst case (certified" in summary


def test_the_study_file_is_named_without_an_absolute_path(rendered) -> None:
    from workbench.study.model import DEFAULT_STUDY

    page = rendered.paths.html.read_text()
    assert str(DEFAULT_STUDY.parent) not in page
    assert "workbench/studies/paper.toml" in page
