"""Drawing of perception results on the colour image (masks, outlines, ids, sizes) for debug images and files."""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

# Distinct, saturated colours (RGB); instance k uses entry k modulo the length.
COLOURS = np.array(
    [[230, 25, 75], [60, 180, 75], [255, 225, 25], [0, 130, 200], [245, 130, 48], [145, 30, 180],
     [70, 240, 240], [240, 50, 230], [210, 245, 60], [250, 190, 212], [0, 128, 128], [170, 110, 40]],
    dtype=np.uint8,
)


def object_size_text(obj) -> str:
    """"N px, W x H x D cm": the mask's valid-depth pixel count and the extent of its points (camera axes)."""
    pixels = int(getattr(obj, "n_mask_pixels", int(np.count_nonzero(obj.mask))))
    points = getattr(obj, "points", None)
    if points is None or len(points) == 0:
        return f"{pixels} px"
    extent = (points.max(axis=0) - points.min(axis=0)) * 100.0
    return f"{pixels} px, {extent[0]:.0f}x{extent[1]:.0f}x{extent[2]:.0f} cm"


def draw_overlay(rgb: np.ndarray, objects: Sequence, alpha: float = 0.45) -> np.ndarray:
    """A copy of rgb (H, W, 3) uint8 with each object's mask tinted and outlined, its box and a label.

    The label is "#id label score | pixels, extent": touching instances are told apart by their
    outlines and ids. ``objects`` are DetectedObject-like: instance_id, label, score, bbox
    (u0, v0, u1, v1), mask (H, W), and optionally n_mask_pixels and points (M, 3).
    """
    out = rgb.astype(np.float32).copy()
    for obj in objects:
        colour = COLOURS[obj.instance_id % len(COLOURS)].astype(np.float32)
        out[obj.mask] = (1 - alpha) * out[obj.mask] + alpha * colour
    out = np.clip(out, 0, 255).astype(np.uint8)
    thickness = max(1, round(rgb.shape[1] / 960))
    scale = 0.35 * max(1.0, rgb.shape[1] / 800)
    for obj in objects:
        colour = tuple(int(c) for c in COLOURS[obj.instance_id % len(COLOURS)])
        contours, _ = cv2.findContours(obj.mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        cv2.drawContours(out, contours, -1, colour, thickness)
        u0, v0, u1, v1 = (int(x) for x in obj.bbox)
        cv2.rectangle(out, (u0, v0), (u1 - 1, v1 - 1), colour, max(1, thickness // 2))
        text = f"#{obj.instance_id} {obj.label} {obj.score:.2f} | {object_size_text(obj)}"
        (tw, th), base = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, thickness)
        top = max(0, v0 - th - base - 2)
        cv2.rectangle(out, (u0, top), (u0 + tw + 2, top + th + base + 2), colour, -1)
        cv2.putText(out, text, (u0 + 1, top + th + 1), cv2.FONT_HERSHEY_SIMPLEX, scale, (0, 0, 0), thickness,
                    cv2.LINE_AA)
    return out
