"""Parallel-jaw gripper model: validated dimensions and the boxes that make up its collision shape.

Gripper frame (graspnetAPI / AnyGrasp convention): origin at the grasp centre (midway between the two
contacts), x = approach direction (from the palm towards the object), y = closing direction, z = x cross y.
The finger tips lie at x = +depth; the fingers run back from there by `finger_length`; the palm sits
behind the fingers. With an opening `width` the inner finger faces are at y = +-width / 2.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

# Order of the parts returned by GripperConfig.boxes (the collision checker and the markers use it).
PART_NAMES = ("left_finger", "right_finger", "palm", "closing_region")


@dataclass(frozen=True)
class GripperConfig:
    """Dimensions of a parallel-jaw gripper in metres; defaults approximate the Franka Hand.

    Opening:
        max_width: largest opening between the inner finger faces (Franka Hand: 0.08 m).
        min_width: smallest object width the gripper can hold (contact distance).
        width_margin: extra opening beyond the contact distance, split over both sides, so that the
            fingers start clear of the surface.
    Fingers:
        finger_length: finger extent along the approach axis (x).
        finger_width: finger extent along the gripper z axis; reported as the grasp `height`.
        finger_thickness: finger extent along the closing axis (y).
    Palm (the hand body behind the fingers):
        palm_depth: extent along x; palm_width: extent along y; palm_height: extent along z.
    """

    max_width: float = 0.08
    min_width: float = 0.002
    width_margin: float = 0.01
    finger_length: float = 0.05
    finger_width: float = 0.02
    finger_thickness: float = 0.01
    palm_depth: float = 0.06
    palm_width: float = 0.2
    palm_height: float = 0.06

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            if not np.isfinite(value):
                raise ValueError(f"GripperConfig.{name} must be finite, got {value}")
        positive = (
            "max_width",
            "finger_length",
            "finger_width",
            "finger_thickness",
            "palm_depth",
            "palm_width",
            "palm_height",
        )
        for name in positive:
            if getattr(self, name) <= 0:
                raise ValueError(f"GripperConfig.{name} must be > 0 m, got {getattr(self, name)}")
        if self.min_width < 0 or self.width_margin < 0:
            raise ValueError(
                f"GripperConfig.min_width ({self.min_width}) and width_margin ({self.width_margin}) must be >= 0"
            )
        if self.min_width + self.width_margin >= self.max_width:
            raise ValueError(
                f"GripperConfig: min_width + width_margin ({self.min_width + self.width_margin} m) must be "
                f"below max_width ({self.max_width} m), else no object fits"
            )
        if self.palm_width < self.max_width + 2 * self.finger_thickness:
            # The palm carries both fingers; a narrower palm would not be a parallel-jaw hand.
            raise ValueError(
                f"GripperConfig.palm_width ({self.palm_width} m) must be >= max_width + 2 * finger_thickness "
                f"({self.max_width + 2 * self.finger_thickness} m)"
            )

    @property
    def max_contact_width(self) -> float:
        """Largest distance between two contacts the gripper can close on (opening minus margin)."""
        return self.max_width - self.width_margin

    def opening_for(self, contact_width: np.ndarray) -> np.ndarray:
        """Opening (graspnet `width`) used for contacts `contact_width` (G,) metres apart."""
        return np.minimum(np.asarray(contact_width, dtype=np.float64) + self.width_margin, self.max_width)

    def boxes(self, widths: np.ndarray, depths: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned boxes of the gripper parts in the gripper frame, in PART_NAMES order.

        Args:
            widths: (G,) openings in metres.
            depths: (G,) finger depths past the grasp centre in metres.

        Returns:
            centres (G, 4, 3) and half extents (G, 4, 3) of left finger (+y), right finger (-y), palm and
            the closing region (the free space between the fingers that the object occupies).
        """
        widths = np.asarray(widths, dtype=np.float64).reshape(-1)
        depths = np.asarray(depths, dtype=np.float64).reshape(-1)
        g = widths.shape[0]
        centres = np.zeros((g, 4, 3))
        halves = np.zeros((g, 4, 3))
        finger_x = depths - self.finger_length / 2
        half_t = self.finger_thickness / 2
        for k, sign in ((0, 1.0), (1, -1.0)):
            centres[:, k, 0] = finger_x
            centres[:, k, 1] = sign * (widths / 2 + half_t)
            halves[:, k] = (self.finger_length / 2, half_t, self.finger_width / 2)
        centres[:, 2, 0] = depths - self.finger_length - self.palm_depth / 2
        halves[:, 2] = (self.palm_depth / 2, self.palm_width / 2, self.palm_height / 2)
        centres[:, 3, 0] = finger_x
        halves[:, 3, 0] = self.finger_length / 2
        halves[:, 3, 1] = widths / 2
        halves[:, 3, 2] = self.finger_width / 2
        return centres, halves
