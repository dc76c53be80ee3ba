"""Geometric segmenter and the Perceiver pipeline on rendered table scenes with known instances."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from compass_common.camera import Intrinsics
from compass_perception.backproject import mask_to_cloud
from compass_perception.perception import Perceiver, PerceptionConfig
from compass_perception.segmentation.base import SegmentMask, mask_owners
from compass_perception.segmentation.geometric import GeometricConfig, GeometricSegmenter, Workspace
from scipy.spatial import cKDTree
from unit.perception.perception_synthetic import render_table_scene


@pytest.fixture(scope="module")
def frame():
    return render_table_scene(640, 480)


def _match(masks, frame):
    """Per ground-truth object: best IoU over the valid-depth pixels (= the cloud's points)."""
    valid = np.isfinite(frame.depth)
    ious = []
    for k in range(1, frame.n_objects + 1):
        gt = (frame.instance == k) & valid
        ious.append(max((((m & gt).sum() / (m & valid | gt).sum()) for m in masks), default=0.0))
    return np.array(ious)


@pytest.mark.parametrize("stride", [0, 1, 3])
def test_every_object_found_with_iou_at_least_0_9(frame, stride):
    """Each rendered object gets exactly one mask, cloud IoU with the ground truth >= 0.9."""
    seg = GeometricSegmenter(GeometricConfig(pixel_stride=stride))
    masks = seg.segment(frame.rgb, frame.depth, frame.intrinsics)
    assert len(masks) == frame.n_objects
    ious = _match([m.mask for m in masks], frame)
    assert ious.min() >= 0.9, ious
    assert all(m.label == "object" and m.score == 1.0 for m in masks)
    # The support plane found is the table top (z = 0 in the world): camera height is its distance.
    cam_height = np.linalg.inv(frame.world_to_camera)[2, 3]
    assert seg.last_plane[3] == pytest.approx(cam_height, abs=2e-3)


def test_empty_table_and_out_of_workspace_give_no_objects():
    """A bare table yields no masks; objects outside the workspace box are ignored."""
    bare = render_table_scene(320, 240, objects=[])
    assert GeometricSegmenter().segment(bare.rgb, bare.depth, bare.intrinsics) == []
    full = render_table_scene(320, 240)
    near = GeometricSegmenter(workspace=Workspace(z_min=0.1, z_max=0.3))
    assert near.segment(full.rgb, full.depth, full.intrinsics) == []


def test_geometric_needs_depth(frame):
    """Without depth the geometric segmenter says which depth sources would give it one."""
    with pytest.raises(ValueError, match="needs a depth image"):
        GeometricSegmenter().segment(frame.rgb, None, frame.intrinsics)


def test_perceiver_end_to_end_on_the_rendered_scene(frame):
    """Objects with FPS-sampled clouds on the true surfaces, colours kept, scene cloud and timings."""
    result = Perceiver(PerceptionConfig(points_per_object=512)).process(frame.rgb, frame.depth, frame.intrinsics)
    assert len(result.objects) == frame.n_objects
    assert sorted(o.instance_id for o in result.objects) == list(range(frame.n_objects))
    ids = [o.instance_id for o in result.objects]
    assert len(set(ids)) == len(ids)
    for obj in result.objects:
        assert obj.points.shape == (512, 3) and obj.points.dtype == np.float32
        assert obj.colors.shape == (512, 3) and obj.colors.dtype == np.uint8
        gt_k = np.bincount(frame.instance[obj.mask].clip(0)).argmax()
        truth, _, _ = mask_to_cloud(frame.instance == gt_k, frame.depth, frame.rgb, frame.intrinsics)
        dist, _ = cKDTree(truth).query(obj.points)
        assert np.quantile(dist, 0.99) < 1e-3
        u0, v0, u1, v1 = obj.bbox
        assert obj.mask[v0:v1, u0:u1].sum() == obj.mask.sum() and 0 <= u0 < u1 <= 640
        assert obj.n_mask_pixels == int((obj.mask & np.isfinite(frame.depth)).sum())
    assert result.scene_points.shape[0] > 500 and result.scene_points.shape[1] == 3
    assert set(result.timings) == {"depth_ms", "segmentation_ms", "backprojection_ms", "sampling_ms",
                                   "scene_ms", "total_ms"}
    assert all(v >= 0 for v in result.timings.values())


def test_centroids_agree_with_ground_truth(frame):
    """Object centroids are within 1 cm of the ground-truth visible-surface centroids.

    (FPS spreads points evenly over the surface, so its mean differs by millimetres from the pixel mean.)
    """
    result = Perceiver().process(frame.rgb, frame.depth, frame.intrinsics)
    truths = []
    for k in range(1, frame.n_objects + 1):
        pts, _, _ = mask_to_cloud(frame.instance == k, frame.depth, frame.rgb, frame.intrinsics)
        truths.append(pts.mean(axis=0))
    for obj in result.objects:
        assert min(np.linalg.norm(obj.centroid - t) for t in truths) < 1e-2


BAD = [
    (lambda f: (f.rgb[:0], f.depth, f.intrinsics), "empty colour frame"),
    (lambda f: (f.rgb[..., 0], f.depth, f.intrinsics), r"\(H, W, 3\) uint8"),
    (lambda f: (f.rgb.astype(np.float32), f.depth, f.intrinsics), "uint8"),
    (lambda f: (f.rgb, f.depth, Intrinsics(500, 500, 320, 240, 320, 240)), "do not match"),
    (lambda f: (f.rgb, np.full_like(f.depth, np.nan), f.intrinsics), "no valid pixel"),
    (lambda f: (f.rgb, np.zeros_like(f.depth), f.intrinsics), "no valid pixel"),
    (lambda f: (f.rgb, f.depth[:100], f.intrinsics), "registered to colour"),
    (lambda f: (f.rgb, (f.depth * 1000).astype(np.uint16), f.intrinsics), "float metres"),
    (lambda f: (f.rgb, None, f.intrinsics), "needs a depth image"),
]


@pytest.mark.parametrize("make, match", BAD)
def test_bad_frames_raise_clear_value_errors(frame, make, match):
    """Empty frames, wrong shapes or dtypes, size mismatches and unusable depth: ValueError with a reason."""
    with pytest.raises(ValueError, match=match):
        Perceiver().process(*make(frame))


def test_config_flat_round_trip_and_validation():
    """Dotted names round-trip; unknown names and bad values are refused with the name in the message."""
    config = PerceptionConfig(points_per_object=100, geometric=GeometricConfig(cluster_eps=0.03))
    flat = config.flat()
    assert flat["geometric.cluster_eps"] == 0.03 and flat["grounded_sam.phrases"] == ["object"]
    assert PerceptionConfig.from_flat(flat) == config
    with pytest.raises(ValueError, match="unknown perception parameter 'geometric.eps'"):
        PerceptionConfig.from_flat({"geometric.eps": 1.0})
    with pytest.raises(ValueError, match="segmenter must be one of"):
        PerceptionConfig.from_flat({"segmenter": "yolo"})
    with pytest.raises(ValueError, match="workspace z_min"):
        PerceptionConfig.from_flat({"workspace.z_min": 3.0})
    with pytest.raises(ValueError, match="max_object_candidates"):
        PerceptionConfig(points_per_object=5000)


def test_mask_owners_names_the_objects_under_each_mask():
    truth = np.full((6, 6), -1)
    truth[:, :3], truth[:, 3:5] = 0, 1
    masks = [np.zeros((6, 6), bool) for _ in range(3)]
    masks[0][:, :2] = True  # object 0 only
    masks[1][:, 3:5] = True  # 12 pixels of object 1 ...
    masks[1][0, 2] = True  # ... and 1 of object 0 (under 10%): owned by 1 alone
    masks[2][:, 5] = True  # background only
    owners = mask_owners([SegmentMask(m, "object", 1.0) for m in masks], truth)
    assert owners == [{0}, {1}, set()]
    masks[1][:, 2] = True  # 6 pixels of object 0 against 12 of object 1: a mask over two objects
    assert mask_owners([SegmentMask(masks[1], "object", 1.0)], truth) == [{0, 1}]


def test_an_overhanging_handle_joins_its_object():
    """A kettle's handle seen apart from its body joins it; with overhang_height 0 it stays apart.

    The benchmark scene of seed 5: the handle is seen with a gap wider than the neighbour gap, floating
    9 cm above the table with the table seen beneath it. No mask ever covers two objects.
    """
    from compass_perception.render_scene import build_recording

    rec = build_recording(5)
    kettle = rec.layout.categories.index("kettle")
    cfg = GeometricConfig(plane_distance=0.004)  # config/stack.yaml's
    frame = (rec.view.rgb, rec.view.depth_m, rec.intrinsics)
    joined = mask_owners(GeometricSegmenter(cfg).segment(*frame), rec.view.instance)
    # small regions are absorbed by their neighbour too: with that off as well, only the rule joins it
    apart = mask_owners(GeometricSegmenter(replace(cfg, overhang_height=0.0, absorb_pixels=1)).segment(*frame),
                        rec.view.instance)
    assert sum(kettle in o for o in joined) == 1 and sum(kettle in o for o in apart) >= 2
    assert all(len(o) == 1 for o in joined + apart)
    assert len(joined) == len(rec.layout.categories)


def test_overhang_settings_are_validated():
    with pytest.raises(ValueError, match="overhang_height"):
        GeometricConfig(overhang_height=-0.01)
    with pytest.raises(ValueError, match="attach_distance"):
        GeometricConfig(attach_distance=float("nan"))


def test_overhang_joins_resolve_chains_and_mutual_joins():
    """Two floating pieces that join each other, and a piece joining a piece, end as one object each."""
    from compass_perception.segmentation.geometric import attach_overhangs

    intr = Intrinsics(100.0, 100.0, 50.0, 50.0, 100, 100)
    plane = np.array([0.0, -1.0, 0.0, 0.5])  # table at y = 0.5 m below the camera; up = -y
    depth = np.full((100, 100), 5.0, np.float32)  # the camera sees far past everything: free space below
    cfg = GeometricConfig(overhang_height=0.02, attach_distance=0.05)
    base = np.array([0.0, 0.3, 1.0])  # 0.2 m above the table
    pieces = [base + [dx, 0, 0] + np.random.default_rng(i).normal(0, 0.002, (20, 3)) for i, dx in
              enumerate((0.0, 0.03, 0.06))]
    points = np.concatenate(pieces)
    labels = np.repeat([0, 1, 2], 20)
    out = attach_overhangs(labels, points, plane, depth, intr, 1, cfg)
    assert len(np.unique(out)) == 1  # 0-1 mutual, 2 -> 1: one object
    # a column standing on the table keeps its label and takes the floating piece beside it, and the piece
    # beyond that one (each joins its nearest cluster)
    column = np.stack([np.zeros(40), np.linspace(0.3, 0.49, 40), np.ones(40)], axis=1)
    out = attach_overhangs(np.repeat([0, 1, 2], [40, 20, 20]),
                           np.concatenate([column, pieces[1], pieces[2] + [0.01, 0, 0]]), plane, depth, intr, 1, cfg)
    assert (out == 0).all()
    # with the space below hidden by something nearer, a floating piece stays an object of its own
    near = np.full((100, 100), 0.5, np.float32)
    assert len(np.unique(attach_overhangs(labels, points, plane, near, intr, 1, cfg))) == 3


def _darker_than_table(frame, where: np.ndarray, factor: float = 0.55) -> np.ndarray:
    """The frame's colour image with the pixels `where` painted in the table's own colour, darker."""
    table = frame.rgb[frame.instance == 0].astype(np.float64).mean(axis=0)
    rgb = frame.rgb.copy()
    rgb[where] = np.clip(table * factor, 0, 255).astype(np.uint8)
    return rgb


def test_a_dark_flat_object_of_the_table_hue_is_found_whole():
    """A spoon of the table's hue, darker, lying flat: its 3 mm blade is thinner than plane_distance.

    Depth finds only the 12 mm bowl; the blade joins it by table_lightness (it connects to the bowl's
    object points). With table_lightness 0 the mask is the bowl alone.
    """
    import open3d as o3d

    blade = o3d.geometry.TriangleMesh.create_box(0.16, 0.035, 0.003).translate((-0.08, -0.02, 0.0))
    bowl = o3d.geometry.TriangleMesh.create_box(0.035, 0.035, 0.012).translate((0.08, -0.02, 0.0))
    scene = render_table_scene(640, 480, objects=[blade + bowl])
    spoon = scene.instance == 1
    rgb = _darker_than_table(scene, spoon)
    ious = {}
    for lightness in (20.0, 0.0):
        masks = GeometricSegmenter(GeometricConfig(table_lightness=lightness)).segment(rgb, scene.depth,
                                                                                       scene.intrinsics)
        assert len(masks) == 1
        ious[lightness] = (masks[0].mask & spoon).sum() / (masks[0].mask | spoon).sum()
    assert ious[20.0] >= 0.9 and ious[0.0] < 0.5, ious


def test_a_dark_patch_alone_on_the_table_is_no_object():
    """A shadow or a stain: darker than the table, on its plane, touching no object point: no mask."""
    bare = render_table_scene(320, 240, objects=[])
    v, u = np.mgrid[0:240, 0:320]
    patch = (np.abs(u - 160) < 40) & (np.abs(v - 150) < 20) & (bare.instance == 0)
    rgb = _darker_than_table(bare, patch, factor=0.4)
    assert GeometricSegmenter().segment(rgb, bare.depth, bare.intrinsics) == []
    with pytest.raises(ValueError, match="table_lightness"):
        GeometricConfig(table_lightness=-1.0)
