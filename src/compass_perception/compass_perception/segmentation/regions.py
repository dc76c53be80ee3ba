"""Region growing on an organised (strided) point grid: surface normals, edge tests, connected regions.

Two neighbouring grid points belong to one surface when they are close in 3D and the surface does not
fold inwards between them. The fold test is LCCP's local convexity (Stein et al., CVPR 2014): for
points p_a, p_b with normals n_a, n_b facing the camera, the joint is convex when
(n_a - n_b) . (p_a - p_b) > 0. Objects meet each other, and the table, in concave creases; an object's
own edges (a box's corner, a cup's rim) are convex. A concave joint is cut when its normals differ by
more than `concave_deg`; where the colour changes sharply too (Lab distance above `colour_distance`), a
gentler fold (`colour_concave_deg`) or a half-size depth step is enough: colour is the second cue.
"""

from __future__ import annotations

import cv2
import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree


def smooth_depth(grid: np.ndarray, step: float = 0.01, size: int = 5) -> np.ndarray:
    """The grid (h, w, 3) with its depth smoothed along each pixel's ray.

    Edge-preserving (a bilateral filter whose range kernel is `step` metres), so that a stereo camera's
    quantisation terraces do not read as creases. Invalid (NaN) points stay NaN and do not contribute.
    """
    z = grid[..., 2]
    ok = np.isfinite(z)
    filled = np.where(ok, z, 0.0).astype(np.float32)
    weight = cv2.bilateralFilter(ok.astype(np.float32) * 0 + filled, size, step, size)  # values
    count = cv2.blur(ok.astype(np.float32), (size, size))
    blurred = cv2.blur(filled, (size, size))
    # pixels near invalid ones: a plain masked mean keeps holes from pulling the depth to zero
    near_hole = count < 0.999
    smooth = np.where(near_hole, blurred / np.maximum(count, 1e-6), weight)
    smooth = np.where(near_hole & (np.abs(smooth - filled) > step), filled, smooth)
    with np.errstate(invalid="ignore", divide="ignore"):
        scale = np.where(ok, smooth / z, np.nan)
    return grid * scale[..., None]


def grid_normals(grid: np.ndarray, reach: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """Unit normals (h, w, 3) of an organised grid (h, w, 3) (NaN invalid), towards the camera, and validity.

    Central differences `reach` cells apart on the depth-smoothed grid; where one side is missing or
    beyond a depth step, the one-cell difference is used; normals stay invalid where neither exists.
    Computed per coordinate plane (x, y, z images): the same float32 operations as on (h, w, 3) vectors,
    without the strided access.
    """
    planes = smooth_depth(grid).transpose(2, 0, 1)  # (3, h, w)
    normals = np.full(planes.shape, np.nan, np.float32)
    for r in (1, reach) if reach > 1 else (1,):
        du = np.full(planes.shape, np.nan, np.float32)
        dv = np.full(planes.shape, np.nan, np.float32)
        du[:, :, r:-r] = planes[:, :, 2 * r :] - planes[:, :, : -2 * r]
        dv[:, r:-r] = planes[:, 2 * r :] - planes[:, : -2 * r]
        n = _cross(dv, du)  # x right, y down: du x dv points away from the camera, so dv x du faces it
        with np.errstate(invalid="ignore", divide="ignore"):
            n /= _length(n)
            # a difference across a depth step is not a surface: reject steps much longer than the other side
            step = np.maximum(_length(du), _length(dv))
            ok = _finite(n) & (step < 0.05 * r)
        np.copyto(normals, n, where=ok)
    return np.ascontiguousarray(normals.transpose(1, 2, 0)), _finite(normals)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The cross product a x b (3, ...) of vectors stored as coordinate planes (np.cross's arithmetic)."""
    return np.stack([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _length(v: np.ndarray) -> np.ndarray:
    """Euclidean length (...) of vectors stored as coordinate planes v (3, ...) (x^2 + y^2 first, as einsum)."""
    return np.sqrt((v[0] * v[0] + v[1] * v[1]) + v[2] * v[2])


def _finite(v: np.ndarray) -> np.ndarray:
    """Boolean (...): all three coordinate planes of v (3, ...) are finite."""
    return np.isfinite(v[0]) & np.isfinite(v[1]) & np.isfinite(v[2])


def grid_lab(rgb: np.ndarray, shape: tuple[int, int], stride: int) -> np.ndarray:
    """CIE Lab (h, w, 3) float32 of the colour image averaged over each stride x stride cell."""
    h, w = shape
    small = cv2.resize(rgb[: h * stride, : w * stride], (w, h), interpolation=cv2.INTER_AREA)
    return cv2.cvtColor(small.astype(np.float32) / 255.0, cv2.COLOR_RGB2LAB)


def hue_distance(ab: np.ndarray, other: np.ndarray) -> np.ndarray:
    """Distance (...) between Lab a-b pairs ab (..., 2) and other (..., 2) or (2,).

    np.linalg.norm's arithmetic on the two differences (square, add, root), without its reduction
    over a length-2 axis, which costs more than the arithmetic.
    """
    da = ab[..., 0] - other[..., 0]
    db = ab[..., 1] - other[..., 1]
    return np.sqrt(da * da + db * db)


def neighbour_pairs(shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Flat indices (E,), (E,) of every right and down 4-neighbour pair of an (h, w) grid."""
    h, w = shape
    idx = np.arange(h * w).reshape(h, w)
    a = np.concatenate([idx[:, :-1].ravel(), idx[:-1].ravel()])
    b = np.concatenate([idx[:, 1:].ravel(), idx[1:].ravel()])
    return a, b


def edge_tests(points: np.ndarray, normals: np.ndarray, normal_ok: np.ndarray, lab: np.ndarray | None,
               a: np.ndarray, b: np.ndarray, gap: np.ndarray, concave_deg: float, colour_distance: float,
               colour_concave_deg: float, crease_chroma: float = 0.0,
               flat: np.ndarray | None = None, flat_chroma: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """For pairs (a, b) of flat grid points: (near (E,) bool: within 3 `gap` (E,) metres; joined (E,) bool).

    With `crease_chroma` > 0, a concave crease is cut only where the hue changes across it (Lab a, b
    distance above it; lightness is left out, as shading changes it at every crease). Points marked
    `flat` (P,) lie on the table plane, where depth tells nothing: there a change of hue above
    `flat_chroma` separates them, and with `colour_distance` > 0 a Lab colour edge does.
    Pairs near but not joined are where small regions may be absorbed (`absorb_small`).

    points (P, 3), normals (P, 3), normal_ok (P,), lab (P, 3) or None (no colour cue).
    """
    d = points[a] - points[b]
    dist = _length(d.T)
    near = dist <= 3 * gap
    dn = normals[a] - normals[b]
    both = normal_ok[a] & normal_ok[b]
    convexity = np.einsum("ij,ij->i", dn, d)
    cos = np.einsum("ij,ij->i", normals[a], normals[b])
    concave = both & (convexity < 0)
    cut = concave & (cos < np.cos(np.radians(concave_deg)))
    if lab is not None and crease_chroma > 0:  # a crease with no change of hue is inside one object
        cut &= hue_distance(lab[a, 1:], lab[b, 1:]) > crease_chroma
    if lab is not None and colour_distance > 0:
        colour_edge = np.linalg.norm(lab[a] - lab[b], axis=1) > colour_distance
        weak = concave & (cos < np.cos(np.radians(colour_concave_deg)))
        if flat is not None:  # on the table's plane, depth tells nothing: colour alone separates
            weak |= flat[a] | flat[b]
        cut |= colour_edge & weak
    if lab is not None and flat_chroma > 0 and flat is not None:  # two flat objects side by side
        cut |= flat[a] & flat[b] & (hue_distance(lab[a, 1:], lab[b, 1:]) > flat_chroma)
    return near, (dist <= gap) & ~cut


def regions(n: int, a: np.ndarray, b: np.ndarray, joined: np.ndarray) -> np.ndarray:
    """Connected-component label (n,) of n nodes under the joined pairs (a, b)."""
    graph = coo_matrix((np.ones(int(joined.sum()), np.int8), (a[joined], b[joined])), shape=(n, n))
    return connected_components(graph, directed=False)[1]


def region_members(labels: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
    """The labels >= 0 of labels (P,), ascending, and for each the indices (ascending) holding it.

    One stable sort instead of a full-size comparison per region: `labels == k` gives the same points
    in the same order.
    """
    order = np.argsort(labels, kind="stable")
    ranked = labels[order]
    ids, starts = np.unique(ranked, return_index=True)
    ends = np.append(starts[1:], len(ranked))
    keep = ids >= 0
    return ids[keep], [order[a:b] for a, b in zip(starts[keep], ends[keep], strict=True)]


def smallest_joined(n: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(n,) for each label 0..n-1 the smallest label joined to it through the pairs (a, b) (chains too).

    The look-up the region joins share (overhanging parts, pieces, learned merges): a joined group
    takes its smallest label, a label in no pair keeps its own.
    """
    graph = coo_matrix((np.ones(len(a), np.int8), (np.asarray(a, np.int64), np.asarray(b, np.int64))), shape=(n, n))
    component = connected_components(graph, directed=False)[1]
    smallest = np.full(int(component.max(initial=0)) + 1, n, np.int64)
    np.minimum.at(smallest, component, np.arange(n))
    return smallest[component]


def absorb_small(labels: np.ndarray, member: np.ndarray, min_size: int, a: np.ndarray, b: np.ndarray,
                 near: np.ndarray) -> np.ndarray:
    """Labels (n,) where each region of fewer than `min_size` members joins the large one it borders most.

    Bordering counts near-edges (the thin bands a crease cut leaves); small regions touching no large
    one stay.

    member (n,) marks the nodes taking part (others are -1 on return).
    """
    out = np.where(member, labels, -1)
    ids, counts = np.unique(out[out >= 0], return_counts=True)
    size = np.zeros(int(labels.max(initial=0)) + 1, np.int64)
    size[ids] = counts
    la, lb = out[a], out[b]
    pair = near & (la >= 0) & (lb >= 0) & (la != lb)
    la, lb = la[pair], lb[pair]
    small_a = size[la] < min_size
    small_b = size[lb] < min_size
    # (small, large) votes from both directions
    src = np.concatenate([la[small_a & ~small_b], lb[small_b & ~small_a]])
    dst = np.concatenate([lb[small_a & ~small_b], la[small_b & ~small_a]])
    host = np.full(size.shape, -1, np.int64)
    if src.size:
        key = src * (size.size + 1) + dst
        keys, votes = np.unique(key, return_counts=True)
        s_ids, d_ids = keys // (size.size + 1), keys % (size.size + 1)
        order = np.lexsort((-votes, s_ids))  # per small region, the most-voted host first
        first = np.r_[True, s_ids[order][1:] != s_ids[order][:-1]]
        host[s_ids[order][first]] = d_ids[order][first]
    remap = np.arange(size.size)
    small = (size < min_size) & (host >= 0)
    remap[small] = host[small]
    return np.where(out >= 0, remap[np.maximum(out, 0)], -1)


def relabel(labels: np.ndarray, new: dict[int, int]) -> np.ndarray:
    """Labels (P,) with each label k >= 0 in `new` replaced by new[k] (-1 and others unchanged).

    One look-up instead of a `labels == k` pass per label; the replacements read the original labels,
    so their order does not matter.
    """
    lut = np.arange(int(labels.max(initial=-1)) + 1)
    for k, host in new.items():
        lut[k] = host
    return np.where(labels >= 0, lut[np.maximum(labels, 0)], labels).astype(labels.dtype)


def join_fragments(labels: np.ndarray, points: np.ndarray, max_size: int, radius: float,
                   min_size: int = 1) -> np.ndarray:
    """Labels (n,) where each region of fewer than `max_size` members joins the nearest larger one.

    Nearest: holding the point closest to the region's points, if within `radius` metres (pieces of an
    object cut off by a depth step: a watch's strap, a dart's fins). A fragment of at least `min_size`
    members with no region of `max_size` or more within `radius` joins the nearest larger such
    fragment instead (smallest first), so an object made only of small pieces (a dart seen from afar)
    ends up whole, while specks of noise do not gather into an object. points (n, 3); rows labelled
    -1 are ignored.
    """
    ids, counts = np.unique(labels[labels >= 0], return_counts=True)
    small = ids[counts < max_size]
    large = np.isin(labels, ids[counts >= max_size])
    out = labels.copy()
    if small.size and large.any():
        tree = cKDTree(points[large])
        host_labels = labels[large]
        member = np.isin(labels, small)
        dist, idx = tree.query(points[member], k=1, distance_upper_bound=radius)
        frag = labels[member]
        order = np.lexsort((dist, frag))  # per fragment, its nearest point first
        first = np.r_[True, frag[order][1:] != frag[order][:-1]]
        joins = np.isfinite(dist[order][first])
        out = relabel(labels, dict(zip(frag[order][first][joins].tolist(),
                                       host_labels[idx[order][first][joins]].tolist(), strict=True)))
    # fragments left alone: each joins the nearest larger fragment, smallest first
    ids, counts = np.unique(out[out >= 0], return_counts=True)
    keep = (counts < max_size) & (counts >= min_size)
    size = dict(zip(ids[keep].tolist(), counts[keep].tolist(), strict=True))
    for k in sorted(size, key=size.get):
        larger = np.isin(out, [j for j, n in size.items() if n > size[k]])
        if not larger.any():
            break
        dist, idx = cKDTree(points[larger]).query(points[out == k], k=1, distance_upper_bound=radius)
        if np.isfinite(dist).any():
            host = int(out[larger][idx[int(np.argmin(dist))]])
            size[host] += size.pop(k)
            out[out == k] = host
    return out
