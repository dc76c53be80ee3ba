"""BENCHMARKS.md is what benchmarks/make_benchmarks_md.py renders from the stored result JSONs."""

import importlib.util
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[3]


def _module():
    spec = importlib.util.spec_from_file_location("make_benchmarks_md", REPO / "benchmarks" / "make_benchmarks_md.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses look their module up there
    spec.loader.exec_module(mod)
    return mod


def test_committed_benchmarks_md_matches_the_stored_jsons():
    # a figure typed into BENCHMARKS.md by hand, or a JSON changed without re-rendering, fails here
    assert _module().render() == (REPO / "BENCHMARKS.md").read_text()


def test_operating_point_helpers_read_the_sweep():
    mod = _module()
    sweep = {"sweep": [{"threshold": 0.1, "target_accuracy": 0.8, "abstention_accuracy": 0.85},
                       {"threshold": 0.2, "target_accuracy": 0.7, "abstention_accuracy": 0.92},
                       {"threshold": 0.3, "target_accuracy": 0.5, "abstention_accuracy": 0.99}]}
    assert mod._best90(sweep)["threshold"] == 0.2
    assert mod._at(sweep, 0.3)["target_accuracy"] == 0.5
    assert mod._at(sweep, 0.4) is None and mod._best90({"sweep": []}) is None
    assert mod._reaches(mod._best90(sweep)) == "stays below"
    assert mod._reaches({"target_accuracy": 0.9, "abstention_accuracy": 0.95}) == "reaches"
