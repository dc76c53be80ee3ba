"""Instance labels from radius-graph connected components (ICI step 1 when no labels are given)."""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree


def radius_graph_components(points: np.ndarray, radius: float) -> np.ndarray:
    """Label the connected components of the graph joining points closer than `radius`.

    Args:
        points: (N, 3) float coordinates (metric, any frame).
        radius: edge length threshold, same units as the points.

    Returns:
        (N,) int64 labels 0..K-1, numbered by decreasing component size (ties: first point index).
    """
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3:
        raise ValueError(f"radius_graph_components: points must be (N, 3), got {points.shape}")
    n = len(points)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    pairs = cKDTree(points).query_pairs(radius, output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    sizes = np.bincount(labels)
    first = np.full(len(sizes), n)
    np.minimum.at(first, labels, np.arange(n))
    order = np.lexsort((first, -sizes))
    remap = np.empty_like(order)
    remap[order] = np.arange(len(order))
    return remap[labels].astype(np.int64)
