import numpy as np
import pytest
import torch
from compass_perception.model.ops import (
    ball_query,
    ball_query_reference,
    group_by_instance,
    inverse_distance_interpolate,
    knn_points,
    knn_points_reference,
    radius_graph_components,
    sample_farthest_points,
    sample_farthest_points_reference,
)


def _padded(seed: int = 0) -> tuple[torch.Tensor, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    pts = torch.rand(3, 40, 3, generator=g)
    mask = torch.ones(3, 40, dtype=torch.bool)
    mask[1, 25:] = False
    mask[2, 5:] = False
    return pts, mask


def test_fps_matches_reference_and_skips_padding():
    """Vectorised FPS equals the per-cloud loop and never picks padded points."""
    pts, mask = _padded()
    idx = sample_farthest_points(pts, mask, 8)
    ref = sample_farthest_points_reference(pts, mask, 8)
    assert torch.equal(idx[:2], ref[:2])
    assert bool(mask.gather(1, idx).all())
    # 5 real points, 8 samples: all 5 chosen, then repeats
    assert set(idx[2].tolist()) == set(range(5))


def test_fps_rejects_empty_cloud():
    """A cloud without real points is an error, not a silent pick of padding."""
    pts, mask = _padded()
    mask[0] = False
    with pytest.raises(ValueError, match="at least one real point"):
        sample_farthest_points(pts, mask, 4)


def test_knn_matches_reference_with_padding():
    """knn_points equals the slow loop, including clouds with fewer real points than k."""
    pts, mask = _padded(1)
    q = torch.rand(3, 6, 3, generator=torch.Generator().manual_seed(2))
    d, i = knn_points(q, pts, mask, 7)
    dr, ir = knn_points_reference(q, pts, mask, 7)
    assert torch.allclose(d, dr, atol=1e-5)
    assert torch.equal(i[:2], ir[:2])
    assert bool(mask.gather(1, i.flatten(1)).all())


def test_ball_query_matches_reference():
    """ball_query takes the first k real points in index order inside the radius."""
    pts, mask = _padded(3)
    q = pts[:, :5]
    idx = ball_query(q, pts, mask, 0.3, 6)
    ref = ball_query_reference(q, pts, mask, 0.3, 6)
    assert torch.equal(idx, ref)


def test_inverse_distance_interpolate_exact_at_centres_and_k1_copies():
    """At a centre the interpolation returns that centre's feature; k=1 copies the nearest one."""
    centres = torch.tensor([[[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]])
    feats = torch.arange(8, dtype=torch.float32).view(1, 4, 2)
    cmask = torch.ones(1, 4, dtype=torch.bool)
    out = inverse_distance_interpolate(centres, centres, cmask, feats, k=3, power=1)
    assert torch.allclose(out, feats, atol=1e-4)
    q = torch.tensor([[[0.9, 0.05, 0.0]]])
    assert torch.equal(inverse_distance_interpolate(q, centres, cmask, feats, k=1), feats[:, 1:2])
    # 1/d^2 weights favour the nearest centre more than 1/d
    w1 = inverse_distance_interpolate(q, centres, cmask, feats, k=3, power=1)
    w2 = inverse_distance_interpolate(q, centres, cmask, feats, k=3, power=2)
    assert (w2 - feats[0, 1]).abs().sum() < (w1 - feats[0, 1]).abs().sum()


def test_radius_graph_components_separates_clusters_by_size():
    """Two blobs farther apart than the radius give two labels, the larger blob first."""
    rng = np.random.default_rng(0)
    a = rng.normal(size=(30, 3)) * 0.005
    b = rng.normal(size=(50, 3)) * 0.005 + 1.0
    labels = radius_graph_components(np.concatenate([a, b]), 0.05)
    assert labels.dtype == np.int64
    assert (labels[:30] == 1).all() and (labels[30:] == 0).all()
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        radius_graph_components(np.zeros((4, 2)), 0.1)


def test_group_by_instance_round_trip():
    """Gather then scatter restores every labelled point and leaves padding at the fill value."""
    inst = torch.tensor([[0, 0, 1, 2, -1], [5, 3, 3, -1, -1]])
    ib = group_by_instance(inst)
    assert ib.instance_id.tolist() == [0, 1, 2, 3, 5]
    assert ib.batch.tolist() == [0, 0, 0, 1, 1]
    x = torch.randn(2, 5, 4)
    back = ib.scatter(ib.gather(x), 5)
    valid = inst >= 0
    assert torch.equal(back[valid], x[valid])
    assert (back[~valid] == 0).all()
    with pytest.raises(ValueError, match="no labelled points"):
        group_by_instance(torch.tensor([[0, 1], [-1, -1]]))
