"""pieces.join_pieces: one object's pieces seen apart are joined when the gap is hidden, not when seen through."""

import numpy as np
from compass_perception.segmentation.pieces import PairFeatures, join_pieces, one_object


def _scene(gap_depth: float, occluder: bool):
    """Two same-colour regions (cols 0-9, 20-29) at 1 m; between them an occluder at 0.8 m or nothing."""
    h, w = 10, 30
    low = np.zeros((h, w), np.int64)
    low[:, :10], low[:, 20:] = 1, 2
    cols = np.broadcast_to(np.arange(w), (h, w))
    grid = np.stack([cols * 0.005, np.broadcast_to(np.arange(h)[:, None] * 0.005, (h, w)), np.ones((h, w))], -1)
    grid = grid.astype(np.float64).copy()
    lab = np.zeros((h, w, 3))
    lab[...] = (50.0, 20.0, 10.0)
    height = np.full((h, w), 0.03)
    grid[:, 10:20, 2] = gap_depth
    if occluder:
        low[:, 12:18] = 3
        grid[:, 12:18, 2] = 0.8
        lab[:, 12:18] = (80.0, -30.0, 0.0)
        height[:, 12:18] = 0.1
    return low, grid, lab, height


def test_pieces_behind_an_occluder_are_joined():
    low, grid, lab, height = _scene(np.nan, occluder=True)  # no depth beside the occluder: a stereo shadow
    out = join_pieces(low, grid, lab, height, fx=600.0, stride=4, level_gap=0.05, occluded_gap=0.10, chroma=8.0)
    assert out[0, 0] == out[0, 25] != out[0, 14]
    assert sorted(np.unique(out).tolist()) == [0, 1, 2] and out[0, 0] == 1  # the joined object is the largest


def test_pieces_with_the_table_seen_between_them_stay_apart():
    low, grid, lab, height = _scene(1.2, occluder=False)  # the camera sees the table through the gap
    out = join_pieces(low, grid, lab, height, fx=600.0, stride=4, level_gap=0.05, occluded_gap=0.10, chroma=8.0)
    np.testing.assert_array_equal(out, low)


def test_one_object_needs_one_colour_and_like_heights():
    base = PairFeatures(a=1, b=2, gap_cells=5.0, gap_m=0.03, hue=2.0, chroma=20.0, lightness=3.0, hidden=1.0,
                        seen_past=0.0, other=0.0, tops=(0.03, 0.035))
    assert one_object(base, 0.05, 0.10, 8.0)
    assert not one_object(PairFeatures(**{**base.__dict__, "hue": 12.0}), 0.05, 0.10, 8.0)
    assert not one_object(PairFeatures(**{**base.__dict__, "tops": (0.02, 0.08)}), 0.05, 0.10, 8.0)
    assert not one_object(PairFeatures(**{**base.__dict__, "gap_cells": 1.0}), 0.05, 0.10, 8.0)  # touching
    assert not one_object(PairFeatures(**{**base.__dict__, "gap_m": 0.07}), 0.05, 0.10, 8.0)  # level, too far
