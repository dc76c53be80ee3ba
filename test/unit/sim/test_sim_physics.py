"""The simulator's parts on their own: the hand lifts what it closes on, the camera model, URDF loading."""

from __future__ import annotations

import numpy as np
import pybullet as pb
import pytest
from compass_bringup.sim.cli import parse_trial_id, trial_id
from compass_bringup.sim.gripper import FloatingHand
from compass_bringup.sim.scenes import Intent, Scene
from compass_bringup.sim.trial import LIFT, Grasp, execute
from compass_bringup.sim.world import World, write_obj
from compass_common.camera import Intrinsics
from compass_perception.backproject import backproject_pixels
from compass_perception.benchmark.meshes import box
from compass_perception.benchmark.render import look_at

INTR = Intrinsics(300.0, 300.0, 159.5, 119.5, 320, 240)
TOP_DOWN = np.column_stack([[0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])  # approach -z, closing x


def _cube_scene(tmp_path) -> Scene:
    def build() -> World:
        world = World(tmp_path / "w", table_half=0.4)
        cube = box(0.04, 0.04, 0.05, c=(0.0, 0.0, 0.025))
        world.add_mesh_object("cube", None, [("body", cube.v, cube.f)], [(200, 60, 50)], mass=0.1)
        world.settle()
        return world

    cam = look_at(np.array([0.5, 0.0, 0.5]), np.array([0.0, 0.0, 0.02]))
    return Scene(build, cam, INTR, [Intent("pick it up", 0, "grasp")], {}, build())


def _finger_contacts(world: World, hand: FloatingHand, body: int) -> list[int]:
    return [len(pb.getContactPoints(hand.body, body, linkIndexA=j, physicsClientId=world.client)) for j in (0, 1)]


def test_hand_lifts_the_cube_it_closes_on(tmp_path):
    """A top-down grasp across a 4 cm cube lifts it about LIFT, held between both fingers."""
    scene = _cube_scene(tmp_path)
    world = scene.world
    hand = FloatingHand(world.client, world.folder)
    body = world.objects[0].body
    rest = world.pose(body)[2, 3]
    out = execute(scene, hand, Grasp(np.array([0.0, 0.0, 0.035]), TOP_DOWN, 0.05, 0.01, 0, 1.0))
    rise = world.pose(body)[2, 3] - rest
    assert rise > LIFT - 0.03, rise
    assert all(n > 0 for n in _finger_contacts(world, hand, body))
    assert out["objects"][body]["lifted"]
    world.close()


def test_a_grasp_beside_the_cube_lifts_nothing(tmp_path):
    """Closing on air 15 cm from the cube leaves it on the table and reports no lift."""
    scene = _cube_scene(tmp_path)
    world = scene.world
    hand = FloatingHand(world.client, world.folder)
    body = world.objects[0].body
    out = execute(scene, hand, Grasp(np.array([0.15, 0.0, 0.035]), TOP_DOWN, 0.05, 0.01, 0, 1.0))
    assert abs(world.pose(body)[2, 3] - 0.025) < 0.005
    assert not out["objects"][body]["lifted"] and out["objects"][body]["on_table"]
    assert out["opening_at_end"] < 0.005  # the fingers closed fully on nothing
    world.close()


def test_rendered_depth_back_projects_onto_the_scene(tmp_path):
    """Depth rendered with Intrinsics back-projects (OpenCV convention) onto the table plane and the cube."""
    scene = _cube_scene(tmp_path)
    world, cam = scene.world, scene.camera
    frame = world.render(cam, INTR)
    for body, check in ((world.table, lambda p: np.abs(p[:, 2]).max() < 0.002),
                        (world.objects[0].body, lambda p: (np.abs(p[:, :2]).max() < 0.022) and p[:, 2].max() < 0.052)):
        v, u = np.nonzero(frame.body == body)
        assert len(v) > 100
        pts = backproject_pixels(frame.depth_m, INTR, v, u) @ cam[:3, :3].T + cam[:3, 3]
        assert check(pts)
    world.close()


def _seen_plate(tmp_path, profile: list[tuple[float, float]], rim_from: float):
    """A lathe plate (profile bottom to top) on the table: its scene, body and the points the camera sees.

    Two parts, the rim beyond `rim_from` metres, as the benchmark's plates have, so that the simulator's
    convex pieces leave its inside low; points in the world frame.
    """
    from compass_bringup.sim.scenes import mass_of
    from compass_perception.benchmark.meshes.primitives import lathe

    rim_part, face = lathe(profile, n=32).split(lambda c: np.hypot(c[:, 0], c[:, 1]) > rim_from)

    def build() -> World:
        world = World(tmp_path / "w", table_half=0.4)
        world.add_mesh_object("plate", "plate", [("face", face.v, face.f), ("rim", rim_part.v, rim_part.f)],
                              [(230, 230, 230)] * 2, mass=mass_of(np.concatenate([face.v, rim_part.v])))
        world.settle()
        return world

    cam = look_at(np.array([0.45, 0.0, 0.45]), np.array([0.0, 0.0, 0.01]))
    scene = Scene(build, cam, INTR, [Intent("serve", 0, "support")], {}, build())
    body = scene.world.objects[0].body
    frame = scene.world.render(cam, INTR)
    v, u = np.nonzero(frame.body == body)
    return scene, body, backproject_pixels(frame.depth_m, INTR, v, u) @ cam[:3, :3].T + cam[:3, 3]


def _best_pinch_holds(scene: Scene, body: int, rim) -> None:
    """The pinch of highest quality, executed, holds the plate.

    After lift, hold and shake it touches the hand, clear of the table (it rests at -1 mm; a closing on air
    leaves it there).
    """
    k = int(np.argmax(rim.quality))
    grasp = Grasp(rim.translations[k], rim.rotations[k], float(rim.widths[k]), float(rim.depths[k]), 0, 1.0)
    out = execute(scene, FloatingHand(scene.world.client, scene.world.folder), grasp)
    plate = out["objects"][body]
    assert plate["touching"] and plate["held_after_hold"] and plate["lowest"] > 0.01, plate
    scene.world.close()


def test_a_rim_pinch_from_the_rendered_view_holds_a_plate_as_it_lifts(tmp_path):
    """A plate seen by the camera: the best rim pinch (compass_grasp.rim) lifts it off the table.

    A plate is wider than the hand opens and its lip's faces are not antipodal; this is the grasp that
    holds it. 19 cm across; the lip rises 1.6 cm over its inner 7 mm (its inner wall leans 24 degrees).
    """
    from compass_grasp.gripper import GripperConfig
    from compass_grasp.rim import RimConfig, rim_candidates

    scene, body, pts = _seen_plate(tmp_path, [(0.0, 0.004), (0.08, 0.004), (0.09, 0.008), (0.097, 0.024),
                                              (0.097, 0.026), (0.092, 0.008), (0.03, 0.0)][::-1], 0.085)
    rim = rim_candidates(pts, np.array([0.0, 0.0, 1.0, 0.0]), RimConfig(), GripperConfig())
    assert len(rim) >= 4
    _best_pinch_holds(scene, body, rim)


def test_a_flared_plate_is_held_by_the_tilted_rim_pinch_and_gets_none_straight_down(tmp_path):
    """A round plate whose inner wall leans 59 degrees from the vertical (the household round plates lean 45-60).

    Straight down (hand_tilt_deg 0) the pads would meet that wall 59 degrees off square, past the 45 degree
    limit: no pinch (forced past the limit, that pinch lets the plate fall). The default pinch turns 25
    degrees about the lip's tangent (34 off square) and lifts the plate.
    """
    from compass_grasp.gripper import GripperConfig
    from compass_grasp.rim import RimConfig, rim_candidates

    # 15.4 cm across, 2.2 cm tall: flat inside at 8 mm, sloping up over 2.3 cm to a 4 mm lip; a foot 9 cm across
    scene, body, pts = _seen_plate(tmp_path, [(0.0, 0.0), (0.045, 0.0), (0.05, 0.004), (0.077, 0.018),
                                              (0.077, 0.022), (0.073, 0.022), (0.05, 0.008), (0.0, 0.008)], 0.06)
    plane = np.array([0.0, 0.0, 1.0, 0.0])
    assert len(rim_candidates(pts, plane, RimConfig(hand_tilt_deg=0.0), GripperConfig())) == 0
    rim = rim_candidates(pts, plane, RimConfig(), GripperConfig())
    assert len(rim) >= 4
    _best_pinch_holds(scene, body, rim)


def _cube_urdf(folder, cube, inertial: str = "", visual: str = ""):
    """folder/model.urdf: one link colliding with `cube` (written as collision.obj), with extra URDF text."""
    folder.mkdir()
    write_obj(folder / "collision.obj", cube.v, cube.f)
    (folder / "model.urdf").write_text(
        f'<robot name="t"><link name="base"><inertial>{inertial}<mass value="0.1"/><inertia ixx="1e-4" iyy="1e-4" '
        f'izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial>{visual}'
        '<collision><geometry><mesh filename="collision.obj"/></geometry></collision></link></robot>')
    return folder / "model.urdf"


def test_urdf_with_a_missing_visual_mesh_loads_its_collision_mesh(tmp_path):
    """A URDF whose visual mesh file is absent (as for nine household objects) still loads."""
    urdf = _cube_urdf(tmp_path / "thing", box(0.03, 0.03, 0.03),
                      visual='<visual><geometry><mesh filename="textured.obj"/></geometry></visual>')
    world = World(tmp_path / "w")
    obj = world.add_urdf_object("thing", None, urdf, [0, 0, 0.05], [0, 0, 0, 1])
    lo, hi = world.aabb(obj.body)
    assert np.allclose(hi - lo, 0.03, atol=0.01)
    world.close()


def test_trial_ids_round_trip_and_bad_ids_are_refused():
    """--replay ids: what trial_id writes parses back; anything else is a ValueError that shows the form."""
    assert parse_trial_id(trial_id("procedural", 12, 1)) == ("procedural", 12, 1)
    with pytest.raises(ValueError, match="KIND-sSEED-iINTENT"):
        parse_trial_id("procedural-12-1")


def test_folder_scene_loads_annotated_meshes_and_urdfs_and_asks_for_the_annotated_one(tmp_path):
    """A folder with an annotated mesh and an unannotated URDF: both rest on the table, the mesh gets the intent."""
    import json

    from compass_bringup.sim.scenes import folder_scene, scan_objects

    objects = tmp_path / "objects"
    (objects / "my_bowl").mkdir(parents=True)
    (objects / "thing").mkdir()
    bowl = box(0.12, 0.12, 0.05, c=(0.0, 0.0, 0.025))
    write_obj(objects / "my_bowl" / "mesh.obj", bowl.v, bowl.f)
    cube = box(0.04, 0.04, 0.04)
    write_obj(objects / "thing" / "collision.obj", cube.v, cube.f)
    (objects / "thing" / "model.urdf").write_text(
        '<robot name="t"><link name="base"><inertial><mass value="0.1"/><inertia ixx="1e-4" iyy="1e-4" izz="1e-4" '
        'ixy="0" ixz="0" iyz="0"/></inertial><visual><geometry><mesh filename="collision.obj"/></geometry></visual>'
        '<collision><geometry><mesh filename="collision.obj"/></geometry></collision></link></robot>')
    notes = tmp_path / "annotations.json"
    notes.write_text(json.dumps({"objects": [{"id": "bowl_1", "path": "my_bowl/mesh.obj", "category": "bowl",
                                              "split": "heldout", "pose": "upright",
                                              "rule": {"kind": "whole", "part": "body"}}]}))
    entries = scan_objects(objects, notes)
    assert {(e.name, e.category) for e in entries} == {("my_bowl", "bowl"), ("thing", None)}
    scene = folder_scene(0, entries, tmp_path / "work", n_objects=2, intr=INTR)
    world = scene.world
    assert [i.target for i in scene.intents] == [next(k for k, o in enumerate(world.objects) if o.name == "my_bowl")]
    for o in world.objects:
        assert world.on_table(o) and world.lowest(o) < 0.01
    world.close()


def test_categories_pick_the_intended_objects_and_leave_the_rest_as_clutter(tmp_path, capsys):
    """folder_scene(categories=...): the intents ask only for objects of those categories.

    The CLI refuses --categories without --objects and a category the vocabulary does not have, naming why.
    """
    import json

    from compass_bringup.sim.cli import main
    from compass_bringup.sim.scenes import folder_scene, scan_objects

    objects = tmp_path / "objects"
    notes = []
    for name, category, size in (("my_bowl", "bowl", (0.12, 0.12, 0.05)), ("my_cup", "cup", (0.08, 0.08, 0.1))):
        (objects / name).mkdir(parents=True)
        mesh = box(*size, c=(0.0, 0.0, size[2] / 2))
        write_obj(objects / name / "mesh.obj", mesh.v, mesh.f)
        notes.append({"id": name, "path": f"{name}/mesh.obj", "category": category, "split": "heldout",
                      "pose": "upright", "rule": {"kind": "whole", "part": "body"}})
    path = tmp_path / "annotations.json"
    path.write_text(json.dumps({"objects": notes}))
    entries = scan_objects(objects, path)
    for seed in (0, 1):
        scene = folder_scene(seed, entries, tmp_path / f"work{seed}", n_objects=2, intr=INTR,
                             categories=frozenset({"cup"}))
        assert [scene.world.objects[i.target].name for i in scene.intents] == ["my_cup"]
        scene.world.close()
    with pytest.raises(ValueError, match="plate"):
        folder_scene(0, entries, tmp_path / "none", n_objects=2, intr=INTR, categories=frozenset({"plate"}))
    assert main(["--categories", "plate", "--out", str(tmp_path / "o1")]) == 2
    assert "--categories needs --objects" in capsys.readouterr().err
    assert main(["--objects", str(objects), "--annotations", str(path), "--categories", "plates",
                 "--out", str(tmp_path / "o2")]) == 2
    assert "unknown categories ['plates']" in capsys.readouterr().err


def test_lowest_point_is_the_collision_shapes_not_bullets_loose_aabb(tmp_path):
    """A rod lying on the table: bullet's AABB reaches centimetres below it, `lowest` does not.

    The rod's pieces run diagonally through their own boxes, which bullet turns with the body. The judge
    reads `lowest`: an object that tips over on the table is neither fallen nor knocked off.
    """
    import pybullet as pb
    from scipy.spatial.transform import Rotation

    world = World(tmp_path / "w")
    tilt = Rotation.align_vectors([[1.0, 1.0, 1.0]], [[1.0, 0.0, 0.0]])[0]  # x -> the body's diagonal
    parts = []
    for name, x in (("a", -0.08), ("b", 0.08)):
        m = box(0.16, 0.01, 0.01, c=(x, 0.0, 0.0))
        parts.append((name, tilt.apply(m.v), m.f))
    obj = world.add_mesh_object("rod", None, parts, [(200, 0, 0)] * 2, 0.1)
    quat = tilt.inv().as_quat()  # lay the rod along the world x axis, flat on the table
    pb.resetBasePositionAndOrientation(obj.body, [0, 0, 0.006], quat, physicsClientId=world.client)
    assert world.aabb(obj.body)[0][2] < -0.03, "this shape no longer shows bullet's loose AABB"
    assert abs(world.lowest(obj) - 0.001) < 1e-3
    assert world.on_table(obj, floor=-0.03)
    world.close()


def test_lowest_point_of_a_urdf_with_an_offset_inertial_frame(tmp_path):
    """URDF bodies read their collision vertices from bullet, in the frame their pose is given in."""
    urdf = _cube_urdf(tmp_path / "thing", box(0.04, 0.04, 0.04, c=(0.0, 0.0, 0.02)),
                      inertial='<origin xyz="0.01 0 0.03"/>')
    world = World(tmp_path / "w")
    obj = world.add_urdf_object("thing", None, urdf, [0, 0, 0.2], [0, 0, 0, 1])
    assert obj.hull is not None and abs(world.lowest(obj) - 0.2) < 1e-3
    world.settle()
    assert abs(world.lowest(obj)) < 3e-3
    world.close()
