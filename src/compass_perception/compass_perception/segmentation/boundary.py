"""Learned boundary cue: a small convolutional network that says which neighbouring grid points are one object.

Region growing cuts where depth folds inwards or the colour changes; two touching objects of one hue whose
surfaces continue into each other (a grey box against a grey plate, two flat tools pressed together) show
neither. A network that sees the whole neighbourhood (colour, height above the table, how level the surface
is) can still tell them apart from the shapes around the joint. `BoundaryNet` reads the segmenter's grid
(`boundary_inputs`: 7 channels at the grid's resolution, 320x180 at 1280x720) and gives, for every right
and down 4-neighbour pair, the probability that both points are on one object. The geometric segmenter
cuts the grid edges below `boundary_cut` and hands the mean probability along each region pair's shared
boundary to the merge model (`merging.pair_features`). Trained by `compass-train-boundary` on rendered
clutter frames with ground-truth instances (`train_boundary.py`).
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from safetensors.torch import load_file, save_file
from torch import nn

#: Input channels of `boundary_inputs`, in order.
INPUTS = ("Lab L / 100", "Lab a / 50", "Lab b / 50", "height above the table (m x 10, clipped to -0.5..3)",
          "object point (0/1)", "valid depth (0/1)", "|normal . table normal| (0 where unknown)")
#: The channel of INPUTS that marks the segmenter's object points (the pairs that count are between them).
OBJECT_CHANNEL = INPUTS.index("object point (0/1)")
#: Where the shipped model lives (trained by compass-train-boundary; see its README.md model card).
DEFAULT_BOUNDARY_MODEL = Path(__file__).resolve().parent.parent / "checkpoints" / "region_boundary"


def boundary_inputs(lab: np.ndarray, fg: np.ndarray, height: np.ndarray, normals: np.ndarray,
                    normal_ok: np.ndarray, table_normal: np.ndarray) -> np.ndarray:
    """The network's input (7, h, w) float32 (`INPUTS`) from the segmenter's grid.

    lab (h, w, 3) Lab colour, fg (h, w) object points, height (h, w) metres above the table (NaN where the
    depth is invalid), unit normals (h, w, 3) where normal_ok (h, w).
    """
    upright = np.where(normal_ok, np.abs(np.nan_to_num(normals) @ table_normal.astype(np.float32)), 0.0)
    return np.stack([lab[..., 0] / 100, lab[..., 1] / 50, lab[..., 2] / 50,
                     np.clip(np.nan_to_num(height), -0.05, 0.3) * 10, fg.astype(np.float32),
                     np.isfinite(height).astype(np.float32), upright], axis=0).astype(np.float32)


def _block(cin: int, cout: int) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(cin, cout, 3, padding=1), nn.BatchNorm2d(cout), nn.ReLU(inplace=True),
                         nn.Conv2d(cout, cout, 3, padding=1), nn.BatchNorm2d(cout), nn.ReLU(inplace=True))


class BoundaryNet(nn.Module):
    """A three-level U-Net: (N, 7, h, w) -> (N, 2, h, w) logits of "one object".

    Channel 0 is with the right neighbour, channel 1 with the neighbour below; any h and w (padded to a
    multiple of 8 inside).
    """

    def __init__(self, width: int = 12) -> None:
        super().__init__()
        w = width
        self.e1, self.e2, self.e3, self.e4 = _block(len(INPUTS), w), _block(w, 2 * w), _block(2 * w, 4 * w), \
            _block(4 * w, 4 * w)
        self.d3, self.d2, self.d1 = _block(8 * w, 2 * w), _block(4 * w, w), _block(2 * w, w)
        self.out = nn.Conv2d(w, 2, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Logits (N, 2, h, w) for inputs (N, 7, h, w)."""
        h, w = x.shape[-2:]
        x = F.pad(x, (0, (-w) % 8, 0, (-h) % 8))
        e1 = self.e1(x)
        e2 = self.e2(F.max_pool2d(e1, 2))
        e3 = self.e3(F.max_pool2d(e2, 2))
        e4 = self.e4(F.max_pool2d(e3, 2))
        d3 = self.d3(torch.cat([F.interpolate(e4, scale_factor=2.0), e3], 1))
        d2 = self.d2(torch.cat([F.interpolate(d3, scale_factor=2.0), e2], 1))
        d1 = self.d1(torch.cat([F.interpolate(d2, scale_factor=2.0), e1], 1))
        return self.out(d1)[..., :h, :w]


def edge_targets(instance: torch.Tensor, fg: torch.Tensor) -> list[tuple[torch.Tensor, torch.Tensor]]:
    """Per direction (right, down): target (N, h, w-1 or h-1, w) 1 = one object, and the mask of pairs that count.

    instance (N, h, w) ground-truth ids (>= 0 object, < 0 table or background), fg (N, h, w) the object
    points; a pair counts when both are object points and at least one is on an object.
    """
    out = []
    for first, second in (((..., slice(None, -1)), (..., slice(1, None))),
                          ((..., slice(None, -1), slice(None)), (..., slice(1, None), slice(None)))):
        ta, tb = instance[first], instance[second]
        mask = fg[first] & fg[second] & ((ta >= 0) | (tb >= 0))
        out.append((((ta == tb) & (ta >= 0)).float(), mask))
    return out


def boundary_loss(logits: torch.Tensor, instance: torch.Tensor, fg: torch.Tensor,
                  cut_weight: float = 10.0) -> torch.Tensor:
    """Binary cross-entropy over the counted pairs, pairs on two objects weighted `cut_weight` (they are rare)."""
    (right, right_mask), (down, down_mask) = edge_targets(instance, fg)
    total = logits.new_zeros(())
    for logit, target, mask in ((logits[:, 0, :, :-1], right, right_mask), (logits[:, 1, :-1, :], down, down_mask)):
        if mask.any():
            t = target[mask]
            weight = torch.where(t > 0.5, 1.0, cut_weight)
            total = total + F.binary_cross_entropy_with_logits(logit[mask], t, weight=weight,
                                                               reduction="sum") / weight.sum()
    return total


class BoundaryModel:
    """A trained `BoundaryNet` and what it was trained with; `edge_probability` runs it on one grid."""

    def __init__(self, net: BoundaryNet, card: dict) -> None:
        self.net = net.eval()
        self.card = card
        # for inference, each convolution with its batch norm folded in and its ReLU fused, in channels-last
        # layout: the same outputs (to float rounding) in about half the time on a CPU
        self._fast = copy.deepcopy(self.net)
        for block in (self._fast.e1, self._fast.e2, self._fast.e3, self._fast.e4, self._fast.d3, self._fast.d2,
                      self._fast.d1):
            torch.ao.quantization.fuse_modules(block, [["0", "1", "2"], ["3", "4", "5"]], inplace=True)
        self._fast = self._fast.to(memory_format=torch.channels_last)

    def grid_probability(self, inputs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(h, w-1) and (h-1, w) probabilities that right and down neighbours are one object."""
        with torch.inference_mode():
            x = torch.from_numpy(inputs)[None].contiguous(memory_format=torch.channels_last)
            p = torch.sigmoid(self._fast(x))[0].numpy()
        return p[0, :, :-1], p[1, :-1, :]

    def edge_probability(self, inputs: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """(E,) for 4-neighbour pairs (a, b) of flat grid indices (b = a + 1 or a + w, as `neighbour_pairs`)."""
        right, down = self.grid_probability(inputs)
        w = inputs.shape[2]
        is_right = b == a + 1
        out = np.empty(len(a), np.float32)
        out[is_right] = right[a[is_right] // w, a[is_right] % w]
        out[~is_right] = down[a[~is_right] // w, a[~is_right] % w]
        return out

    def save(self, folder: Path) -> None:
        """model.safetensors and config.json (width, inputs and the card) in folder."""
        folder.mkdir(parents=True, exist_ok=True)
        save_file({k: v.contiguous() for k, v in self.net.state_dict().items()}, str(folder / "model.safetensors"))
        width = self.net.out.in_channels
        (folder / "config.json").write_text(json.dumps({"width": width, "inputs": list(INPUTS), **self.card},
                                                       indent=1) + "\n")

    @classmethod
    def load(cls, folder: str | Path) -> BoundaryModel:
        """From a folder written by `save`; FileNotFoundError / ValueError name what is wrong."""
        folder = Path(folder).expanduser()
        if not (folder / "model.safetensors").is_file() or not (folder / "config.json").is_file():
            raise FileNotFoundError(f"boundary model folder '{folder}' needs model.safetensors and config.json "
                                    "(written by compass-train-boundary)")
        config = json.loads((folder / "config.json").read_text())
        if list(config.get("inputs", [])) != list(INPUTS):
            raise ValueError(f"boundary model '{folder}' was trained on other inputs than this version computes; "
                             "retrain it with compass-train-boundary")
        net = BoundaryNet(int(config["width"]))
        net.load_state_dict(load_file(str(folder / "model.safetensors")))
        return cls(net, {k: v for k, v in config.items() if k not in ("width", "inputs")})
