"""Fixtures for training tests (tiny real text model, synthetic scenes with the benchmark's keys)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "model"))  # compassnet_helpers
from compassnet_helpers import make_tiny_bert  # noqa: E402

torch.set_num_threads(1)


@pytest.fixture(scope="session")
def tiny_text_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return make_tiny_bert(tmp_path_factory.mktemp("tiny_bert_training"))


@pytest.fixture(scope="session")
def tiny_bench(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One tiny benchmark for the session (read only: tests write under their own tmp_path)."""
    from compass_perception.benchmark.generate import generate

    data = tmp_path_factory.mktemp("bench") / "tiny"
    generate("tiny", 0, data, workers=1, progress=False)
    return data
