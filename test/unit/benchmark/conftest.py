"""Shared fixture: one tiny benchmark generated per test session (a couple of seconds)."""

import pytest
from compass_perception.benchmark.generate import generate


@pytest.fixture(scope="session")
def tiny_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench") / "tiny"
    generate("tiny", 0, out, workers=1, progress=False)
    return out
