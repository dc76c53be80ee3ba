"""Local-only model loading shared by the learned backends (segmentation and depth).

Nothing here downloads: a model directory must exist and hold a config.json, else MissingWeightsError
names the parameter that points to it, the path, and where to get the weights.
"""

from __future__ import annotations

from pathlib import Path


class MissingWeightsError(FileNotFoundError):
    """A learned backend's weights are not at the configured local path."""


def require_model_dir(path: str | Path, parameter: str, model: str, source: str) -> Path:
    """Return path as a Path when it is a model directory with config.json, else raise MissingWeightsError.

    ``source`` says where to obtain the weights (a hub repository id) so the message is actionable.
    """
    text = str(path).strip() if path is not None else ""
    if not text:
        raise MissingWeightsError(
            f"{model} weights: parameter '{parameter}' is empty; set it to a local directory saved with "
            f"save_pretrained (download once elsewhere, e.g. `huggingface-cli download {source}`)"
        )
    directory = Path(text).expanduser()
    if not (directory / "config.json").is_file():
        why = "does not exist" if not directory.exists() else "has no config.json"
        raise MissingWeightsError(
            f"{model} weights not found: parameter '{parameter}' = '{directory}' {why}. Nothing is "
            f"downloaded at run time; fetch the weights on a machine with network access (e.g. "
            f"`huggingface-cli download {source} --local-dir {directory}`) and copy them there"
        )
    return directory
