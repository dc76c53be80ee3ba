"""FAKE of the licensed AnyGrasp SDK module `gsnet`, for testing compass_grasp.anygrasp_backend only.

It reproduces the SDK's documented Python surface (AnyGrasp(cfgs), load_net(), get_grasp(points, colors,
lims=..., apply_object_mask=..., dense_grasp=..., collision_detection=...) -> (GraspGroup, cloud)) and
checks that the adapter calls it the documented way. It detects nothing: it returns the grasps a test put
in `FakeAnyGrasp.next_grasps`. It lives in the test folder and is never a default of anything.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


class FakeGraspGroup:
    """The attributes of graspnetAPI.GraspGroup that the adapter reads."""

    def __init__(self, translations, rotation_matrices, widths, heights, depths, scores, object_ids):
        self.translations = np.asarray(translations, dtype=np.float32).reshape(-1, 3)
        self.rotation_matrices = np.asarray(rotation_matrices, dtype=np.float32).reshape(-1, 3, 3)
        self.widths = np.asarray(widths, dtype=np.float32)
        self.heights = np.asarray(heights, dtype=np.float32)
        self.depths = np.asarray(depths, dtype=np.float32)
        self.scores = np.asarray(scores, dtype=np.float32)
        self.object_ids = np.asarray(object_ids, dtype=np.int32)

    def __len__(self) -> int:
        return int(self.translations.shape[0])


class FakeAnyGrasp:
    """Stands in for gsnet.AnyGrasp; records every call for the test to inspect."""

    next_grasps: FakeGraspGroup | None = None
    calls: list[dict] = []

    def __init__(self, cfgs):
        for name in ("checkpoint_path", "max_gripper_width", "gripper_height", "top_down_grasp", "debug"):
            if not hasattr(cfgs, name):
                raise AttributeError(f"cfgs has no {name!r} (the SDK reads it)")
        if not 0 <= cfgs.max_gripper_width <= 0.1:
            raise ValueError("the SDK requires max_gripper_width in [0, 0.1]")
        self.cfgs = cfgs
        self.loaded = False

    def load_net(self):
        if not Path(self.cfgs.checkpoint_path).is_file():
            raise FileNotFoundError(self.cfgs.checkpoint_path)
        self.loaded = True

    def get_grasp(self, points, colors, lims=None, apply_object_mask=True, dense_grasp=False, collision_detection=True):
        if not self.loaded:
            raise RuntimeError("load_net() was not called")
        if points.dtype != np.float32 or colors.dtype != np.float32:
            raise TypeError("the SDK takes float32 points and colours")
        if points.ndim != 2 or points.shape[1] != 3 or colors.shape != points.shape:
            raise ValueError("points and colours must be (N, 3)")
        if colors.min() < 0 or colors.max() > 1:
            raise ValueError("colours must be in [0, 1]")
        if lims is None or len(lims) != 6:
            raise ValueError("lims must be [xmin, xmax, ymin, ymax, zmin, zmax]")
        FakeAnyGrasp.calls.append(
            {
                "points": points,
                "colors": colors,
                "lims": list(lims),
                "apply_object_mask": apply_object_mask,
                "dense_grasp": dense_grasp,
                "collision_detection": collision_detection,
            }
        )
        return FakeAnyGrasp.next_grasps, None


class FakeAnyGraspWithMask(FakeAnyGrasp):
    """A fake SDK build whose get_grasp also takes a per-point region mask (to test steering)."""

    def get_grasp(
        self,
        points,
        colors,
        lims=None,
        apply_object_mask=True,
        dense_grasp=False,
        collision_detection=True,
        region_mask=None,
    ):
        out = super().get_grasp(points, colors, lims, apply_object_mask, dense_grasp, collision_detection)
        FakeAnyGrasp.calls[-1]["region_mask"] = region_mask
        return out
