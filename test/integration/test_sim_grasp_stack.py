"""A physics scene replayed as a rosbag2 recording through compass-stack, whose grasp is then executed.

The pybullet scene's camera frame is written as an RGB-D bag (compass-render-scene's format), replayed
into compass-stack (real nodes, another process), and the GraspResult the stack publishes for the intent
is executed by the floating hand in the same scene: the intended object must come off the table.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pybullet as pb
from compass_bringup.paths import config_file
from compass_bringup.ros.demo import _Collector
from compass_bringup.sim.gripper import FloatingHand
from compass_bringup.sim.scenes import procedural_scene
from compass_bringup.sim.trial import LIFTED, Grasp, execute
from compass_grasp.grasp_set import quaternion_to_rotation
from compass_perception.benchmark.generate import compose_scene
from compass_perception.render_scene import RenderedView, SceneIntent, SceneRecording, choose_plan, write_recording

from compass_common import topics

BIN = Path(sys.executable).parent
SEED, INTENT = 3, 0  # a scene and intent the stack gets right (test_sim_grasp.py executes the same one offline)


def test_grasp_from_the_stack_on_a_replayed_physics_scene_lifts_the_object(tmp_path, ros_env, spawn):
    """compass-stack's grasp for the recorded intent, executed in physics, lifts the intended object."""
    scene = procedural_scene(SEED, tmp_path / "scene")
    world = scene.world
    frame = world.render(scene.camera, scene.intrinsics)
    slot = {o.body: k for k, o in enumerate(world.objects)}
    instance = np.vectorize(lambda b: slot.get(int(b), -1 if b == world.table else -2))(frame.body).astype(np.int16)
    intent = scene.intents[INTENT]
    plan = choose_plan(SEED)
    rec = SceneRecording(plan, compose_scene(plan), scene.intrinsics, scene.camera,
                         RenderedView(frame.rgb, frame.depth_m, instance),
                         [SceneIntent(intent.text, "positive", intent.target, world.objects[intent.target].category,
                                      intent.affordance)])
    bag = tmp_path / "bag"
    write_recording(rec, bag, frames_per_intent=3)

    stack = spawn([str(BIN / "compass-stack"), "--params", str(config_file("stack.yaml"))])
    for node in ("perception_node", "compassnet_node", "grasp_node"):
        stack.wait_for_log(f"{node} ready", 180)  # raises with the log if the stack exits
    collector = _Collector(int(ros_env["ROS_DOMAIN_ID"]))
    try:
        collector.wait_for_stack(60)
        spawn([str(BIN / "compass-bag"), "play", str(bag), "--loop", "--topics", topics.COLOR_IMAGE,
               topics.CAMERA_INFO, topics.DEPTH_IMAGE])
        result, _ = collector.ask(intent.text, 120)
    finally:
        collector.close()
    assert result.has_grasp, f"{result.status}: {result.reason}\n{stack.log_text()[-2000:]}"
    p, q = result.grasp.pose.position, result.grasp.pose.orientation
    cam = scene.camera
    rot = cam[:3, :3] @ quaternion_to_rotation(np.array([[q.x, q.y, q.z, q.w]]))[0]
    centre = cam[:3, :3] @ np.array([p.x, p.y, p.z]) + cam[:3, 3]
    world = scene.settled()
    hand = FloatingHand(world.client, world.folder)
    target = world.objects[intent.target].body
    rest = world.pose(target)[2, 3]
    execute(scene, hand, Grasp(centre, rot, result.grasp.width, result.grasp.depth, -1, result.grasp.score))
    rise = world.pose(target)[2, 3] - rest
    fingers = [len(pb.getContactPoints(hand.body, target, linkIndexA=j, physicsClientId=world.client)) for j in (0, 1)]
    lowest = pb.getAABB(target, -1, physicsClientId=world.client)[0][2]
    assert rise > LIFTED, f"intended object rose {rise:.3f} m"
    assert lowest > LIFTED, f"intended object's lowest point at {lowest:.3f} m: not clear of the table"
    assert all(n > 0 for n in fingers), f"finger contacts {fingers}"
    world.close()
