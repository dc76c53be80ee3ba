"""compass-sim-grasp end to end: two procedural scenes through the real pipeline, lifts checked in physics.

Each scene is rendered, the shipped CompassNet and the antipodal planner choose a grasp for one intent,
and the floating hand executes it; the test then replays that grasp from the settled state and reads
pybullet itself (the intended object's height, contacts with both fingers) rather than the trial record.
"""

from __future__ import annotations

import numpy as np
import pybullet as pb
import pytest
from compass_bringup.paths import config_file
from compass_bringup.pipeline import Pipeline, PipelineConfig
from compass_bringup.sim.gripper import FloatingHand
from compass_bringup.sim.scenes import procedural_scene
from compass_bringup.sim.trial import LIFTED, Grasp, execute, run_trial

#: (scene seed, intent index) pairs the shipped stack gets right (benchmarks/results/sim_grasp_procedural.json).
TRIALS = [(3, 0), (6, 0)]


@pytest.fixture(scope="module")
def pipeline() -> Pipeline:
    return Pipeline(PipelineConfig.from_params_file(config_file("stack.yaml")))


@pytest.mark.parametrize(("seed", "intent"), TRIALS)
def test_the_stacks_grasp_lifts_the_intended_object(tmp_path, pipeline, seed, intent):
    """The stack picks the intended object, and executing its grasp raises that object > 10 cm, held by both fingers."""
    scene = procedural_scene(seed, tmp_path / "scene")
    trial = run_trial(scene, intent, pipeline, seed, pictures=False)
    rec = trial["methods"]["compass"]
    assert trial["status"] == "ok", trial["reason"]
    assert rec["right_object"], trial
    world = scene.settled()
    hand = FloatingHand(world.client, world.folder, pipeline.config.grasp.gripper)
    target = world.objects[scene.intents[intent].target].body
    others = [o for o in world.objects if o.body != target]
    rest = world.pose(target)[2, 3]
    g = rec["grasp"]
    closing = np.array(g["closing"])
    approach = np.array(g["approach"])
    rotation = np.column_stack([approach, closing, np.cross(approach, closing)])
    execute(scene, hand, Grasp(np.array(g["centre"]), rotation, g["width"], g["depth"], -1, g["score"], g["opening"]))
    rise = world.pose(target)[2, 3] - rest
    lowest = world.lowest(world.objects[scene.intents[intent].target])
    fingers = [len(pb.getContactPoints(hand.body, target, linkIndexA=j, physicsClientId=world.client)) for j in (0, 1)]
    # the record rounds the pose to micrometres and its axes to 1e-6, and contact is sensitive to that: a few
    # millimetres of a 15 cm lift, where a different outcome (a drop, a slip) differs by centimetres
    assert abs(rise - rec["intended_rise"]) < 5e-3, "the same grasp in the rebuilt scene moved differently"
    assert rise > LIFTED, f"intended object rose {rise:.3f} m"
    assert lowest > LIFTED, f"intended object's lowest point at {lowest:.3f} m: not clear of the table"
    assert all(n > 0 for n in fingers), f"finger contacts {fingers}"
    assert all(world.on_table(b) for b in others)
    assert rec["success"] and rec["lifted_intended"]
    world.close()
