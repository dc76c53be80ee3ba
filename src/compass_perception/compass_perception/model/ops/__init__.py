"""Point-cloud ops on padded batches of clouds (a boolean `mask` marks real points)."""

from .ball_query import ball_query, ball_query_reference
from .components import radius_graph_components
from .instances import InstanceBatch, group_by_instance
from .interpolate import interpolation_weights, inverse_distance_interpolate
from .knn import knn_points, knn_points_reference
from .sample_farthest_points import sample_farthest_points, sample_farthest_points_reference

__all__ = [
    "InstanceBatch",
    "ball_query",
    "ball_query_reference",
    "group_by_instance",
    "interpolation_weights",
    "inverse_distance_interpolate",
    "knn_points",
    "knn_points_reference",
    "radius_graph_components",
    "sample_farthest_points",
    "sample_farthest_points_reference",
]
