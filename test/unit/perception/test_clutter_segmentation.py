"""Cluttered tabletop frames (compass_perception.clutter) and the geometric segmenter on them.

Procedural objects only, so this runs without the real meshes; benchmarks/bench_segmentation.py
--clutter measures the same on 60 frames with real meshes.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from compass_perception.clutter import OTHER_ID, TABLE_ID, render_clutter
from compass_perception.segmentation.geometric import GeometricConfig, GeometricSegmenter
from compass_perception.segmentation.regions import join_fragments
from compass_perception.segmentation.scoring import score_frame, summarise


@pytest.fixture(scope="module")
def frames():
    # seed 6: four objects, no distractor; seed 1: five objects and a robot arm; seed 2: six and a wall;
    # seed 9: a cup whose inside is cut from its outer wall at the rim; seed 31: two jars, two pliers and
    # a spoon touching (seeds 9 and 31 had a split or a merge before rim_closed and the on-plane hue cut)
    return {seed: render_clutter(seed) for seed in (1, 2, 6, 9, 31)}


def test_frames_pile_touching_objects_with_sensor_like_depth(frames):
    """4-8 objects, some touching in the image; depth has holes at edges and 1 mm steps; truth marks table."""
    for frame in frames.values():
        ids = np.unique(frame.instance[frame.instance >= 0])
        assert 4 <= len(ids) <= 8 and (frame.instance == TABLE_ID).any()
        touching = 0
        for k in ids:
            grown = cv2.dilate((frame.instance == k).astype(np.uint8), np.ones((5, 5), np.uint8)) > 0
            touching += bool(np.isin(frame.instance[grown], ids[ids != k]).any())
        assert touching >= 2
        hit = np.isfinite(frame.depth_clean)
        holes = hit & ~np.isfinite(frame.depth_m)
        assert 0.005 < holes.sum() / hit.sum() < 0.3
        valid = frame.depth_m[np.isfinite(frame.depth_m)]
        assert np.allclose(valid * 1000, np.round(valid * 1000), atol=1e-3)
    assert frames[1].arm and frames[2].wall


@pytest.mark.parametrize("seed", [1, 6, 9, 31])
def test_every_object_found_whole_and_apart(frames, seed):
    """Each object gets one mask (IoU >= 0.85 with its full ground-truth mask), none merges or splits."""
    frame = frames[seed]
    masks = [m.mask for m in GeometricSegmenter().segment(frame.rgb, frame.depth_m, frame.intrinsics)]
    score = score_frame(masks, frame.instance)
    assert score.found == score.objects and min(score.ious) >= 0.85
    assert score.merges == 0 and score.splits == 0


def test_the_table_is_found_beside_a_wall(frames):
    """With a wall behind the table the support plane is still the table (normal within 1 degree)."""
    frame = frames[2]
    seg = GeometricSegmenter()
    masks = [m.mask for m in seg.segment(frame.rgb, frame.depth_m, frame.intrinsics)]
    up = np.linalg.inv(frame.camera_to_table)[:3, 2]
    assert np.degrees(np.arccos(abs(float(seg.last_plane[:3] @ up)))) < 1.0 and seg.last_upright
    assert score_frame(masks, frame.instance).found == 6


def test_the_table_box_removes_what_is_not_on_the_table(frames):
    """A box 5 cm high keeps only objects lower than that; nothing kept is mostly arm."""
    frame = frames[1]
    low = GeometricSegmenter(GeometricConfig(box_height=0.05)).segment(frame.rgb, frame.depth_m, frame.intrinsics)
    every = GeometricSegmenter().segment(frame.rgb, frame.depth_m, frame.intrinsics)
    assert len(low) < len(every)
    for m in low:
        assert (frame.instance[m.mask] == OTHER_ID).mean() < 0.5


def test_scoring_counts_matches_merges_and_splits():
    """IoU matching, a mask over two objects (merge) and an object over two masks (split)."""
    truth = np.full((10, 20), -1, np.int16)
    truth[:, :5], truth[:, 5:10], truth[:, 10:20] = 0, 1, 2
    whole = truth == 0
    merged = (truth == 1) | (truth == 2)
    left, right = np.zeros_like(whole), np.zeros_like(whole)
    left[:, :2], right[:, 2:5] = True, True
    s = score_frame([whole, merged], truth, min_pixels=1)
    assert s.objects == 3 and s.ious[0] == 1.0 and s.merges == 1 and s.splits == 0 and s.found == 2
    s = score_frame([left, right], truth, min_pixels=1)
    assert s.splits == 1 and s.merges == 0 and s.found == 1 and s.ious[0] == pytest.approx(0.6)
    total = summarise([score_frame([whole, truth == 1, truth == 2], truth, min_pixels=1), s])
    assert total["frames_with_split"] == 1 and total["clean_frame_share"] == 0.5 and total["objects_found"] == 4


def test_fragments_with_no_large_region_near_join_the_nearest_larger_one():
    """Pieces all under the size limit join the nearest larger piece within the radius; specks do not."""
    def piece(x0: float, n: int) -> np.ndarray:  # n points 3 mm apart along x, 0.5 m from the camera
        return np.stack([x0 + 0.003 * np.arange(n), np.zeros(n), np.full(n, 0.5)], axis=1)

    # a: 20 points; b: 12 points 13 mm beyond a; c: 8 points far away; d: a 2-point speck 12 mm beyond b
    points = np.concatenate([piece(0.0, 20), piece(0.07, 12), piece(0.5, 8), piece(0.115, 2)])
    labels = np.repeat([0, 1, 2, 3], [20, 12, 8, 2])
    out = join_fragments(labels, points, max_size=100, radius=0.02, min_size=5)
    assert (out[labels == 1] == 0).all()
    assert (out[labels == 2] == 2).all() and (out[labels == 3] == 3).all()
    # with a region of max_size or more within the radius, a fragment joins that one (the first round)
    assert (join_fragments(labels, points, max_size=15, radius=0.02, min_size=5)[labels == 1] == 0).all()
