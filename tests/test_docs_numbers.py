"""The figures the pages quote are the ones in their results files (verification/pages.py)."""

from __future__ import annotations

import json

import pytest

from verification import pages


def test_every_marker_matches_its_results_file():
    assert pages.problems() == []


def test_the_readme_is_a_reference_of_at_most_300_lines():
    assert len((pages.ROOT / "README.md").read_text().splitlines()) <= 300


def test_no_page_links_outside_the_clone():
    for page in pages.pages():
        assert "../shared" not in page.read_text(), page.name


def test_a_stale_number_is_found(tmp_path, monkeypatch):
    (tmp_path / "r.json").write_text(json.dumps({"a": {"b": [1.5, 22190]}}))
    monkeypatch.setattr(pages, "RESULTS", tmp_path)
    good = "x <!--num r.json a.b.1 ,d-->22 190<!--/num--> y"
    assert pages.fill(good) == good
    stale = good.replace("22 190", "22 191")
    assert pages.fill(stale) == good
    with pytest.raises(pages.PageError, match="no key 'a.c'"):
        pages.fill("<!--num r.json a.c .3g-->1<!--/num-->")
    with pytest.raises(pages.PageError, match="no results file"):
        pages.fill("<!--num nope.json a .3g-->1<!--/num-->")
    (tmp_path / "t.md").write_text("| a |\n|---|\n| 1 |\n")
    inc = "<!--include t.md-->\nold\n<!--/include-->"
    assert pages.fill(inc) == "<!--include t.md-->\n| a |\n|---|\n| 1 |\n<!--/include-->"


def test_an_unmarked_measurement_is_found():
    text = ("took 1.5 s and 3 %, 2.5× faster, a 3×3 tensor\n```\nin code 2.0 s\n```\n"
            "<!--num f k .2f-->0.06<!--/num--> s")
    assert [t for _, t in pages.unmarked(text)] == ["1.5 s", "3 %", "2.5×"]
    assert pages.unmarked("<!--include t.md-->\n| 2.0 s |\n<!--/include-->\n4 s") == [(4, "4 s")]


def test_a_section_and_a_text_file_are_included(tmp_path, monkeypatch):
    (tmp_path / "s.md").write_text("# T\n\n## one\n1\n## two\n2\n")
    (tmp_path / "t.txt").write_text("a b\n")
    monkeypatch.setattr(pages, "RESULTS", tmp_path)
    assert pages.fill("<!--include s.md#2-->\n<!--/include-->") == \
        "<!--include s.md#2-->\n## two\n2\n<!--/include-->"
    assert pages.fill("<!--include t.txt-->\n<!--/include-->") == \
        "<!--include t.txt-->\n```text\na b\n```\n<!--/include-->"
    with pytest.raises(pages.PageError, match="no section 5"):
        pages.fill("<!--include s.md#5-->\n<!--/include-->")
