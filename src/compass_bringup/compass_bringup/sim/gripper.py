"""A floating parallel-jaw hand for pybullet, built from the planner's GripperConfig (Franka Hand sizes).

The hand is a small URDF written at run time: a palm link and two prismatic fingers whose inner faces
sit at y = +-q (q = the joint position, half the opening). Its frame is the planner's gripper frame
(x = approach, y = closing) shifted so that the finger tips lie at x = 0: a grasp (centre, rotation,
depth) is reached with the hand frame at centre + depth * approach. A fixed constraint to the world
carries the palm, so the hand moves where it is told without a robot arm, and the fingers close under a
force limit like the real hand's.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pybullet as pb
from compass_grasp.grasp_set import rotation_to_quaternion
from compass_grasp.gripper import GripperConfig

#: Franka Hand: 70 N continuous grasp force; each finger pushes with half of it.
GRASP_FORCE_N = 70.0
#: Rubber finger pads; bullet multiplies the two bodies' coefficients.
FINGER_FRICTION = 1.0
#: Torsional friction of the pads, so that an object held off its centre of mass does not spin freely
#: about the closing axis (point contacts of rigid boxes have none of the real pads' contact patch).
FINGER_SPINNING_FRICTION = 0.02


def hand_urdf(g: GripperConfig) -> str:
    """URDF text of the hand: palm behind the fingers, two prismatic fingers along y."""
    L, t, h = g.finger_length, g.finger_thickness, g.finger_width
    half = g.max_width / 2

    def box(size, xyz, rgba):
        geo = f'<geometry><box size="{size[0]} {size[1]} {size[2]}"/></geometry>'
        org = f'<origin xyz="{xyz[0]} {xyz[1]} {xyz[2]}"/>'
        return (f"<visual>{org}{geo}<material name='m{rgba[0]}'><color rgba='{' '.join(map(str, rgba))}'/>"
                f"</material></visual><collision>{org}{geo}</collision>")

    def finger(name, sign):
        return (f'<link name="{name}"><inertial><mass value="0.05"/><inertia ixx="1e-5" iyy="1e-5" izz="1e-5" '
                f'ixy="0" ixz="0" iyz="0"/></inertial>{box((L, t, h), (-L / 2, sign * t / 2, 0), (0.2, 0.2, 0.2, 1))}'
                f'</link><joint name="{name}_joint" type="prismatic"><parent link="palm"/><child link="{name}"/>'
                f'<axis xyz="0 {sign} 0"/><limit lower="0" upper="{half}" effort="{GRASP_FORCE_N}" '
                f'velocity="0.2"/></joint>')

    palm = box((g.palm_depth, g.palm_width, g.palm_height), (-L - g.palm_depth / 2, 0, 0), (0.8, 0.8, 0.85, 1))
    return (f'<?xml version="1.0"?><robot name="compass_hand"><link name="palm"><inertial><mass value="0.7"/>'
            f'<inertia ixx="1e-3" iyy="1e-3" izz="1e-3" ixy="0" ixz="0" iyz="0"/></inertial>{palm}</link>'
            f'{finger("left_finger", 1)}{finger("right_finger", -1)}</robot>')


def hand_pose(centre: np.ndarray, rotation: np.ndarray, depth: float, back_off: float = 0.0):
    """World position and xyzw quaternion of the hand frame for a grasp, `back_off` metres up its approach."""
    approach = rotation[:, 0]
    pos = np.asarray(centre, float) + (depth - back_off) * approach
    return pos, [float(v) for v in rotation_to_quaternion(rotation)[0]]


class FloatingHand:
    """The hand in a pybullet world: teleport, move its base along straight lines, open, close."""

    FINGERS = (0, 1)
    PARK = (50.0, 0.0, 1.0)  # out of every camera's view

    def __init__(self, client: int, folder: Path, config: GripperConfig | None = None, max_force: float = 400.0):
        self.client = client
        self.config = config or GripperConfig()
        urdf = Path(folder) / "compass_hand.urdf"
        urdf.write_text(hand_urdf(self.config))
        self.body = pb.loadURDF(str(urdf), list(self.PARK), useFixedBase=False, physicsClientId=client)
        self.max_force = max_force
        for link in (-1, *self.FINGERS):
            pb.changeDynamics(self.body, link, lateralFriction=FINGER_FRICTION,
                              spinningFriction=FINGER_SPINNING_FRICTION, physicsClientId=client)
        pos, quat = pb.getBasePositionAndOrientation(self.body, physicsClientId=client)
        self.constraint = pb.createConstraint(self.body, -1, -1, -1, pb.JOINT_FIXED, [0, 0, 0], [0, 0, 0], pos,
                                              childFrameOrientation=quat, physicsClientId=client)
        self.pos, self.quat = np.array(pos), list(quat)

    def teleport(self, pos, quat, opening: float | None = None) -> None:
        """Put the hand at a pose (no physics between), fingers at `opening` (default fully open)."""
        q = (self.config.max_width if opening is None else opening) / 2
        pb.resetBasePositionAndOrientation(self.body, list(pos), list(quat), physicsClientId=self.client)
        pb.resetBaseVelocity(self.body, [0, 0, 0], [0, 0, 0], physicsClientId=self.client)
        for j in self.FINGERS:
            pb.resetJointState(self.body, j, q, 0.0, physicsClientId=self.client)
        self.pos, self.quat = np.asarray(pos, float), list(quat)
        self._hold_base()
        self.set_opening(2 * q)

    def _hold_base(self) -> None:
        pb.changeConstraint(self.constraint, list(self.pos), jointChildFrameOrientation=self.quat,
                            maxForce=self.max_force, physicsClientId=self.client)

    def set_opening(self, width: float, force: float = GRASP_FORCE_N / 2) -> None:
        """Drive both fingers towards an opening (metres) with at most `force` newtons each."""
        for j in self.FINGERS:
            pb.setJointMotorControl2(self.body, j, pb.POSITION_CONTROL, targetPosition=width / 2, force=force,
                                     maxVelocity=0.1, physicsClientId=self.client)

    def move_to(self, pos, quat=None, speed: float = 0.15, step=None, dt: float = 1 / 240) -> None:
        """Move the base in a straight line at `speed` m/s, stepping the world through `step()`."""
        target = np.asarray(pos, float)
        if quat is not None:
            self.quat = list(quat)
        start = self.pos.copy()
        n = max(1, int(np.ceil(np.linalg.norm(target - start) / (speed * dt))))
        for i in range(1, n + 1):
            self.pos = start + (target - start) * i / n
            self._hold_base()
            step()

    def opening(self) -> float:
        """Current distance between the inner finger faces (metres)."""
        return float(sum(pb.getJointState(self.body, j, physicsClientId=self.client)[0] for j in self.FINGERS))
