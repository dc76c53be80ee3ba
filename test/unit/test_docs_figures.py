"""README.md, docs/*.md and BENCHMARKS.md state what the stored results give (benchmarks/render_docs.py).

After a new result is stored, `.venv/bin/python benchmarks/render_docs.py` rewrites the figures.
"""

import importlib.util
import json
import re
import shutil
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("render_docs", REPO / "benchmarks" / "render_docs.py")
render_docs = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(render_docs)

#: Files whose every percentage and millisecond figure must be a rendered one.
FULLY_RENDERED = ["README.md", "docs/compassnet.md", "docs/stack.md"]


def test_documents_agree_with_the_stored_results():
    """Regenerating every figure and BENCHMARKS.md from benchmarks/results changes no file."""
    assert render_docs.check() == [], "run .venv/bin/python benchmarks/render_docs.py"


def test_a_changed_result_is_caught(tmp_path):
    """A stored figure that moves makes the README, the docs citing it and BENCHMARKS.md disagree."""
    results = tmp_path / "results"
    shutil.copytree(REPO / "benchmarks" / "results", results)
    path = results / "grounding" / "compassnet" / "real_people.json"
    data = json.loads(path.read_text())
    data["result"]["target_instance_accuracy"] -= 0.1
    path.write_text(json.dumps(data))
    bad = render_docs.check(results)
    assert "BENCHMARKS.md" in bad and "README.md" in bad


def test_unknown_marker_names_are_errors():
    with pytest.raises(KeyError, match="unknown figure 'no.such'"):
        render_docs.render("<!--fig:no.such-->1%<!--/fig-->", {}, {}, "x.md")
    with pytest.raises(KeyError, match="unknown block 'nothing'"):
        render_docs.render("<!--block:nothing-->\nrow\n<!--/block-->", {}, {}, "x.md")


@pytest.mark.parametrize("name", FULLY_RENDERED)
def test_no_figure_outside_a_marker(name):
    """Every percentage and every millisecond figure in these files comes from a stored result."""
    text = (REPO / name).read_text()
    text = render_docs.BLOCK.sub("", render_docs.FIG.sub("", text))
    loose = re.findall(r"\d+(?:\.\d+)? ?(?:%|ms\b)", text)
    assert not loose, f"{name}: figures not rendered from benchmarks/results: {loose}"


def test_benchmarks_md_fits_the_size_limit():
    assert len((REPO / "BENCHMARKS.md").read_bytes()) <= 25_000
