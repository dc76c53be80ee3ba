"""plan_grasps drives any GraspBackend through its declared properties, never by its type."""

import numpy as np
import pytest
from compass_grasp.backends import GraspBackend
from compass_grasp.grasp_set import GraspSet
from compass_grasp.planner import GraspConfig, plan_grasps
from compass_grasp.synthetic import SyntheticScene, make_cylinder, make_table


@pytest.fixture
def scene():
    cyl = make_cylinder(1024, xy=(0.0, 0.0), radius=0.03, height=0.11, seed=1)
    return SyntheticScene([cyl], make_table([cyl], extent=0.4, seed=2))


class FixedBackend:
    """A backend of no known class: one top-down grasp on the cylinder, records what it was handed."""

    def __init__(self, uses_completion: bool, measures_affordance: bool):
        self.uses_completion = uses_completion
        self.measures_affordance = measures_affordance
        self.calls: list[dict] = []

    def sample(self, target_points, scene, target_affordance=None, object_id=-1, *, known_normals=None, lone=None,
               colors=None):
        self.calls.append({"n": len(target_points), "obstacles": len(scene.obstacle_points),
                           "known_normals": known_normals, "colors": colors})
        down = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-1.0, 0.0, 0.0]]).T  # x (approach) = -z
        grasps = GraspSet.create(rotations=down[None], translations=[[0.0, 0.0, 0.09]], widths=[0.075],
                                 heights=[0.02], depths=[0.02], grasp_scores=[0.7], affordances=0.25,
                                 object_ids=object_id)
        return grasps, {"candidates": 1}


def _plan(scene, backend, **config):
    aff = np.ones(len(scene.points))
    colors = np.full((len(scene.points), 3), 90, np.uint8)
    return plan_grasps(scene.points, aff, scene.instance, 0, scene.scene_points, GraspConfig(**config),
                       backend=backend, colors=colors)


def test_a_backend_that_does_not_measure_gets_its_affordance_measured(scene):
    """measures_affordance False: the planner measures affordance between the fingers (1.0 here, not 0.25)."""
    backend: GraspBackend = FixedBackend(uses_completion=False, measures_affordance=False)
    d = _plan(scene, backend)
    assert d.status == "ok", d.reason
    assert d.grasps.affordances[0] == pytest.approx(1.0)
    call = backend.calls[0]
    assert call["colors"].shape == (call["n"] + call["obstacles"], 3) and (call["colors"] == 90).any()


def test_a_backend_that_measures_keeps_its_affordance(scene):
    """measures_affordance True: the backend's own affordance ranks the grasp."""
    d = _plan(scene, FixedBackend(uses_completion=False, measures_affordance=True))
    assert d.status == "ok" and d.grasps.affordances[0] == pytest.approx(0.25)


@pytest.mark.parametrize("uses", [False, True])
def test_completion_walls_go_only_to_a_backend_that_uses_them(scene, uses):
    """complete_to_plane adds walls (known normals, more points, colours for each) only when uses_completion."""
    backend = FixedBackend(uses_completion=uses, measures_affordance=True)
    d = _plan(scene, backend, complete_to_plane=True)
    call = backend.calls[0]
    assert (call["known_normals"] is not None) == uses
    assert (len(d.completion) > 0) == uses
    assert len(call["colors"]) == call["n"] + call["obstacles"]
