"""The viewer page is one self-contained file: no external resource, the scene embedded and safe."""

import json
import re

import pytest

from flatpilot.errors import InvalidInput
from flatpilot.viz.viewer import viewer_html, write_viewer


def _embedded_scene(page):
    raw = re.search(r'<script id="flatpilot-scene" type="application/json">(.*?)</script>', page, re.S).group(1)
    return json.loads(raw)


def test_page_references_nothing_outside_itself(big_scene):
    page = viewer_html(big_scene)
    assert not re.search(r"https?://|//[a-z0-9.-]+\.[a-z]{2,}/", page, re.I)
    assert not re.search(r"<(script|link|img|iframe)[^>]*\s(src|href)=", page, re.I)
    assert not re.search(r"@import|url\(\s*['\"]?(?!data:)[a-z]", page, re.I)
    assert page.count("<script") == page.count("</script>") == 3


def test_scene_is_embedded_thinned_and_rounded(big_scene):
    scene = _embedded_scene(viewer_html(big_scene, max_samples=1000))
    flown = scene["robots"][0]["flown"]
    assert len(flown["t"]) <= 1000 and len(flown["p"]) == len(flown["q"]) == len(flown["t"])
    assert flown["t"][0] == 0.0 and flown["t"][-1] == 12.0
    assert len(scene["boxes"]) == len(big_scene["boxes"])
    assert scene["status"] == big_scene["status"]
    assert all(len(repr(x)) <= 12 for x in flown["p"][1])


def test_text_cannot_break_out_of_the_page(scene):
    scene["title"] = "</script><b>bold</b>"
    scene["robots"][0]["name"] = "</script><script>alert(1)</script>"
    page = viewer_html(scene)
    assert "<b>bold</b>" not in page and "<script>alert(1)" not in page
    assert page.count("</script>") == 3
    assert _embedded_scene(page)["robots"][0]["name"] == "</script><script>alert(1)</script>"
    assert "<title>&lt;/script&gt;&lt;b&gt;bold&lt;/b&gt;</title>" in page


def test_write_into_a_directory_or_a_file(scene, tmp_path):
    assert write_viewer(scene, tmp_path) == tmp_path / "index.html"
    other = write_viewer(scene, tmp_path / "flight.html")
    assert other.read_text(encoding="utf-8") == (tmp_path / "index.html").read_text(encoding="utf-8")


def test_bad_scene_writes_nothing(scene, tmp_path):
    scene["robots"][0]["frame"] = "y"
    with pytest.raises(InvalidInput, match=r'scene\["robots"\]\[0\]\["frame"\]'):
        write_viewer(scene, tmp_path)
    assert list(tmp_path.iterdir()) == []
