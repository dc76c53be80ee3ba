"""Colours for affordance heat maps (RViz clouds, overlay pictures): one colour map for the whole stack."""

from __future__ import annotations

import numpy as np

# Grey-blue for no affordance through yellow to red for full affordance; readable on dark and light.
_STOPS = np.array([0.0, 0.35, 0.7, 1.0])
_COLOURS = np.array([[70, 90, 140], [60, 170, 200], [250, 210, 60], [220, 30, 30]], dtype=np.float64)


def heat_colors(values: np.ndarray) -> np.ndarray:
    """(N,) values in [0, 1] (clipped; NaN -> 0) -> (N, 3) uint8 RGB."""
    v = np.nan_to_num(np.asarray(values, dtype=np.float64), nan=0.0).clip(0.0, 1.0)
    return np.stack([np.interp(v, _STOPS, _COLOURS[:, c]) for c in range(3)], axis=-1).round().astype(np.uint8)


def project(points: np.ndarray, intrinsics) -> np.ndarray:
    """Camera-frame points (N, 3) -> pixel coordinates (N, 2) float (OpenCV centre convention)."""
    z = np.where(points[:, 2] > 1e-6, points[:, 2], np.nan)
    u = points[:, 0] * intrinsics.fx / z + intrinsics.cx
    return np.stack([u, points[:, 1] * intrinsics.fy / z + intrinsics.cy], axis=1)


_BOX_EDGES = [(0, 1), (1, 3), (3, 2), (2, 0), (4, 5), (5, 7), (7, 6), (6, 4), (0, 4), (1, 5), (2, 6), (3, 7)]


def draw_gripper(image: np.ndarray, intrinsics, translation: np.ndarray, rotation: np.ndarray,
                 centres: np.ndarray, halves: np.ndarray, colour=(40, 220, 60), thickness: int = 2) -> None:
    """Draw the gripper's boxes (fingers, palm; gripper-frame centres (P, 3) and half sizes (P, 3)) in place."""
    import cv2

    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], np.float64)
    for centre, half in zip(centres, halves, strict=True):
        corners = translation + (centre + signs * half) @ rotation.T
        uv = project(corners, intrinsics)
        if not np.isfinite(uv).all():
            continue
        for a, b in _BOX_EDGES:
            cv2.line(image, tuple(np.round(uv[a]).astype(int)), tuple(np.round(uv[b]).astype(int)), colour,
                     thickness, cv2.LINE_AA)


def draw_result(rgb: np.ndarray, intrinsics, points: np.ndarray, affordance: np.ndarray, title: str,
                grasp: dict | None = None, boxes: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """The colour image with the affordance heat map splatted on the object points and the gripper drawn.

    Args:
        rgb: (H, W, 3) uint8 colour image.
        intrinsics: camera intrinsics of the image.
        points: (N, 3) camera-frame object points.
        affordance: (N,) affordance of the points.
        title: text written at the top (the intent and the decision).
        grasp: {"translation": (3,), "rotation": (3, 3)} of the chosen grasp, or None.
        boxes: gripper-frame (centres (P, 3), halves (P, 3)) of the chosen grasp's boxes.
    """
    import cv2

    out = (rgb.astype(np.float32) * 0.55 + 255 * 0.45 * 0.35).astype(np.uint8)
    if len(points):
        uv = project(points, intrinsics)
        ok = np.isfinite(uv).all(axis=1)
        order = np.argsort(affordance[ok])  # hot points drawn last, on top
        colours = heat_colors(affordance[ok][order])
        for (u, v), c in zip(np.round(uv[ok][order]).astype(int), colours, strict=True):
            cv2.circle(out, (int(u), int(v)), 2, tuple(int(x) for x in c), -1)
    if grasp is not None and boxes is not None:
        draw_gripper(out, intrinsics, np.asarray(grasp["translation"]), np.asarray(grasp["rotation"]), *boxes,
                     colour=(20, 20, 20), thickness=4)
        draw_gripper(out, intrinsics, np.asarray(grasp["translation"]), np.asarray(grasp["rotation"]), *boxes)
    import textwrap

    scale = rgb.shape[1] / 640
    lines = [w for part in title.split("\n") for w in textwrap.wrap(part, 62) or [""]]
    font, size, thick = cv2.FONT_HERSHEY_SIMPLEX, 0.55 * scale, max(1, round(scale))
    for k, line in enumerate(lines):
        y = int((22 + 22 * k) * scale)
        # a dark box behind each line (an outline drawn with a thicker stroke has wider glyph advances
        # in OpenCV's Hershey fonts, so it does not line up with the text)
        (w, h), base = cv2.getTextSize(line, font, size, thick)
        cv2.rectangle(out, (4, y - h - 4), (12 + w, y + base + 2), (0, 0, 0), -1)
        cv2.putText(out, line, (8, y), font, size, (255, 255, 255), thick, cv2.LINE_AA)
    return out
