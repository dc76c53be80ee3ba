"""One trial: render a scene, run the stack's pipeline on an intent, execute a grasp in physics, judge it.

Each trial executes three grasps from the same settled state: the stack's choice ("compass"), the best
grasp on the object the stack chose when the affordance is ignored ("object_baseline": uniform
affordance on that object) and the best grasp anywhere in the scene ("scene_baseline": uniform affordance
on every segmented object, highest confidence wins). Execution: pre-grasp 10 cm back along the approach
axis with the fingers pre-shaped, approach, close with the hand's force, lift 15 cm, hold 1 s, shake.
Success: after the shake the intended object still touches the hand and hangs clear of the table (its
lowest point more than 5 cm above the table top), and no other object left the table.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from compass_grasp.collision import SceneModel, widest_free_opening
from compass_grasp.planner import GraspConfig, GraspDecision, plan_grasps
from compass_perception.benchmark.vocabulary import CATEGORIES
from scipy.spatial import cKDTree

from compass_bringup.pipeline import Pipeline, PipelineResult
from compass_bringup.sim.gripper import FloatingHand, hand_pose
from compass_bringup.sim.scenes import Scene
from compass_bringup.sim.world import RenderedFrame

METHODS = ("compass", "object_baseline", "scene_baseline")
PRE_GRASP = 0.10
LIFT = 0.15
#: Lifted: the object's lowest point ends this far above the table top (z = 0) while it touches the hand. A
#: rise of the object's centre would fail an object held off its centre, which swings in the fingers (a plate
#: or a bowl by its rim, a saw by one end) yet hangs in the air, and would pass one dragged along the table.
LIFTED = 0.05
DEPTH_NOISE = 0.001  # metres, like compass-render-scene's recordings


@dataclass
class Grasp:
    """A grasp in the world frame: centre (3,), rotation (3,3) (x approach, y closing), width, depth.

    `opening` is the finger opening the hand approaches with (None: `width`, the planned one).
    """

    centre: np.ndarray
    rotation: np.ndarray
    width: float
    depth: float
    instance: int
    score: float
    opening: float | None = None


def observe(scene: Scene, seed: int) -> RenderedFrame:
    """The camera frame the stack sees, with DEPTH_NOISE of depth noise drawn from `seed`."""
    frame = scene.settled().render(scene.camera, scene.intrinsics)
    noise = np.random.default_rng([seed, 99]).normal(0, DEPTH_NOISE, frame.depth_m.shape).astype(np.float32)
    return RenderedFrame(frame.rgb, frame.depth_m + noise, frame.body)


def instance_bodies(result: PipelineResult, frame: RenderedFrame, bodies: list[int]) -> dict[int, int]:
    """Perceived instance id -> the body most of its mask shows (-1 when the mask shows no object)."""
    out = {}
    for o in result.perception.objects:
        ids = frame.body[o.mask]
        ids = ids[np.isin(ids, bodies)]
        out[int(o.instance_id)] = int(np.bincount(ids).argmax()) if len(ids) else -1
    return out


def _to_world(cam: np.ndarray, grasps, g: int, opening: float | None = None) -> Grasp:
    rot = cam[:3, :3] @ grasps.rotations[g]
    return Grasp(cam[:3, :3] @ grasps.translations[g] + cam[:3, 3], rot, float(grasps.widths[g]),
                 float(grasps.depths[g]), int(grasps.object_ids[g]), float(grasps.scores[g]), opening)


def unclaimed_scene_points(result: PipelineResult, config: GraspConfig) -> np.ndarray:
    """Scene points that belong to no segmented object (the table, clutter), as plan_grasps finds them."""
    scene = np.asarray(result.perception.scene_points, dtype=np.float64).reshape(-1, 3)
    scene = scene[np.isfinite(scene).all(axis=1)]
    pts = result.affordance.points
    if not len(scene) or not len(pts):
        return scene
    dist, _ = cKDTree(pts).query(scene, k=1, distance_upper_bound=max(config.scene_merge_radius, 1e-9))
    return scene[~np.isfinite(dist)]


def preshape_opening(result: PipelineResult, decision: GraspDecision, leftover: np.ndarray,
                     config: GraspConfig) -> float:
    """The opening the hand approaches the decision's best grasp with: the widest the stack's view leaves free.

    Checked in the camera frame with what the planner knew: the target's points and completion walls, the
    other objects and the unclaimed scene points as obstacles, the support plane it found.
    """
    aff, g = result.affordance, decision.best
    on = aff.instance == decision.target_instance
    model = SceneModel(np.concatenate([aff.points[on], decision.completion]),
                       np.concatenate([aff.points[~on], leftover]), decision.support_plane,
                       config.plane_clearance, config.min_approach_elevation_deg)
    gs = decision.grasps
    return widest_free_opening(model, gs.rotations[g], gs.translations[g], float(gs.widths[g]), float(gs.depths[g]),
                               config.gripper)


def choose_grasps(pipeline: Pipeline, result: PipelineResult, cam: np.ndarray) -> dict[str, Grasp | None]:
    """Each method's grasp in the world frame, with its pre-grasp opening (None: that method has no grasp)."""
    aff = result.affordance
    out: dict[str, Grasp | None] = dict.fromkeys(METHODS)
    d = result.decision
    cfg = pipeline.config.grasp
    leftover = unclaimed_scene_points(result, cfg)
    if d is not None and d.best is not None:
        out["compass"] = _to_world(cam, d.grasps, d.best, preshape_opening(result, d, leftover, cfg))
    if not aff.instance_ids:
        return out
    uniform = np.ones_like(aff.affordance)
    scene_pts = result.perception.scene_points
    best = None
    for iid in aff.instance_ids:
        dec = plan_grasps(aff.points, uniform, aff.instance, int(iid), scene_pts, cfg, backend=pipeline.grasp_backend)
        if dec.best is None:
            continue
        g = _to_world(cam, dec.grasps, dec.best, preshape_opening(result, dec, leftover, cfg))
        if int(iid) == aff.target_instance:
            out["object_baseline"] = g
        if best is None or g.score > best.score:
            best = g
    out["scene_baseline"] = best
    return out


def execute(scene: Scene, hand: FloatingHand, grasp: Grasp, snapshot: bool = False) -> dict:
    """Run one grasp from the current state; returns what physics says happened (and a picture at closing)."""
    world = scene.world
    rest = {o.body: world.pose(o.body)[:3, 3].copy() for o in world.objects}
    # an object counts as fallen when its lowest point sinks 3 cm below where it rested (or it leaves the table)
    floor = {o.body: min(world.lowest(o), 0.0) - 0.03 for o in world.objects}
    pos, quat = hand_pose(grasp.centre, grasp.rotation, grasp.depth, back_off=PRE_GRASP)
    # Pre-shaped: a hand open to its full 8 cm reaches past the fingers the planner checked, into the table
    # under a tilted grasp (a plate's rim) or into a neighbour; the planned opening alone leaves an object
    # a little wider than seen to meet a finger on the way in.
    hand.teleport(pos, quat, opening=grasp.width if grasp.opening is None else grasp.opening)
    world.step(24)
    target, _ = hand_pose(grasp.centre, grasp.rotation, grasp.depth)
    hand.move_to(target, speed=0.1, step=world.step)
    hand.set_opening(0.0)
    world.step(120)
    picture = world.render(scene.camera, scene.intrinsics).rgb if snapshot else None
    top = target + [0, 0, LIFT]
    hand.move_to(top, speed=0.1, step=world.step)
    world.step(240)  # hold
    held_after_hold = {o.body: bool(world.contacts(hand.body, o.body)) for o in world.objects}
    for k in range(4):  # shake: +-3 cm along two horizontal axes
        for d in ([0.03, 0, 0], [-0.03, 0, 0], [0, 0.03, 0], [0, -0.03, 0]):
            hand.move_to(top + np.array(d) * (1 if k % 2 == 0 else 0.5), speed=0.3, step=world.step)
    hand.move_to(top, speed=0.3, step=world.step)
    world.step(48)
    per_object = {}
    for o in world.objects:
        rise = float(world.pose(o.body)[2, 3] - rest[o.body][2])
        lowest = world.lowest(o)
        touching = bool(world.contacts(hand.body, o.body))
        per_object[o.body] = {"rise": round(rise, 5), "lowest": round(lowest, 5), "touching": touching,
                              "lifted": lowest > LIFTED and touching, "held_after_hold": held_after_hold[o.body],
                              "on_table": world.on_table(o, floor[o.body])}
    return {"objects": per_object, "opening_at_end": round(hand.opening(), 4), "picture": picture}


def on_region(scene: Scene, obj_index: int, affordance: str, grasp: Grasp) -> bool | None:
    """Whether the part nearest to the grasp's contacts carries `affordance` (None: no part labels)."""
    obj = scene.world.objects[obj_index]
    if obj.category is None or len(obj.parts) < 2:
        return None
    region = set(CATEGORIES[obj.category].parts_with(affordance))
    if not region or not set(obj.parts) & set(CATEGORIES[obj.category].parts):
        return None
    pose = scene.world.pose(obj.body)
    contacts = grasp.centre + np.outer([-0.5, 0.0, 0.5], grasp.rotation[:, 1] * grasp.width)
    best, name = np.inf, None
    for part, pts in obj.parts.items():
        w = pts @ pose[:3, :3].T + pose[:3, 3]
        d = float(np.linalg.norm(w[None] - contacts[:, None], axis=2).min())
        if d < best:
            best, name = d, part
    return name in region


def run_trial(scene: Scene, intent_index: int, pipeline: Pipeline, seed: int, pictures: bool = True) -> dict:
    """Everything about one (scene, intent): the stack's decision and each method's physical outcome.

    Every grasp runs in the scene as it settled (rebuilt from scratch after anything moved it), so a
    trial's outcome does not depend on the trials before it and --replay gives the same physics.
    """
    intent = scene.intents[intent_index]
    frame = observe(scene, seed)
    world = scene.world  # the settled world: its object records (body ids) hold for every rebuild
    result = pipeline.run(frame.rgb, frame.depth_m, scene.intrinsics, intent.text)
    bodies = [o.body for o in world.objects]
    body_of = instance_bodies(result, frame, bodies)
    intended = world.objects[intent.target]
    index_of = {o.body: k for k, o in enumerate(world.objects)}
    chosen_body = body_of.get(int(result.affordance.target_instance), -1)
    grasps = choose_grasps(pipeline, result, scene.camera)
    methods = {}
    closing_picture = None
    for name in METHODS:
        g = grasps[name]
        if name == "scene_baseline":
            chosen = body_of.get(g.instance, -1) if g is not None else -1
        else:
            chosen = chosen_body
        rec = {"chosen_object": index_of.get(chosen, -1), "right_object": chosen == intended.body,
               "has_grasp": g is not None}
        if g is not None:
            world = scene.settled()
            region = on_region(scene, intent.target, intent.affordance, g) if chosen == intended.body else None
            scene.dirty = True
            hand = FloatingHand(world.client, world.folder, pipeline.config.grasp.gripper)
            out = execute(scene, hand, g, snapshot=pictures and name == "compass")
            if name == "compass":
                closing_picture = out["picture"]
            objs = out["objects"]
            others = [b for b in bodies if b != intended.body]
            lifted = objs[intended.body]["lifted"]
            knocked = [index_of[b] for b in others if not objs[b]["on_table"] and not objs[b]["lifted"]]
            rec.update({
                "grasp": {"centre": np.round(g.centre, 6).tolist(), "approach": np.round(g.rotation[:, 0], 6).tolist(),
                          "closing": np.round(g.rotation[:, 1], 6).tolist(), "width": round(g.width, 6),
                          "opening": None if g.opening is None else round(g.opening, 6),
                          "depth": round(g.depth, 6), "score": round(g.score, 4)},
                "lifted_intended": bool(lifted), "intended_rise": objs[intended.body]["rise"],
                "intended_lowest": objs[intended.body]["lowest"],
                "wrong_object_lifted": any(objs[b]["lifted"] for b in others),
                "knocked_off": knocked, "success": bool(lifted and not knocked),
                "on_region": region,
            })
        else:
            rec.update({"lifted_intended": False, "wrong_object_lifted": False, "knocked_off": [], "success": False,
                        "on_region": None})
        methods[name] = rec
    return {
        "intent": intent.text, "affordance": intent.affordance, "intended_object": intent.target,
        "intended_category": intended.category, "intended_name": intended.name,
        "status": result.status, "reason": result.reason, "methods": methods,
        "timings_ms": {k: round(v, 1) for k, v in result.timings_ms.items()},
        "_frame": frame, "_result": result, "_closing": closing_picture,
    }


def _rate(values: list[bool]) -> dict:
    n = len(values)
    return {"n": n, "k": int(sum(values)), "rate": round(sum(values) / n, 4) if n else None}


def summarize(trials: list[dict]) -> dict:
    """Per method: right-object rate, grasp success given the right object, intent success, region, wrong lifts."""
    def block(ts: list[dict]) -> dict:
        out = {}
        for m in METHODS:
            recs = [t["methods"][m] for t in ts]
            right = [r for r in recs if r["right_object"]]
            region = [r["on_region"] for r in right if r.get("on_region") is not None]
            out[m] = {
                "right_object": _rate([r["right_object"] for r in recs]),
                "grasp_success_given_right_object": _rate([r["success"] for r in right]),
                "intent_success": _rate([r["success"] for r in recs]),
                "grasp_on_affordance_region": _rate(region),
                "wrong_object_lifts": _rate([r["wrong_object_lifted"] for r in recs]),
                "knocked_others_off": _rate([bool(r["knocked_off"]) for r in recs]),
                "no_grasp": _rate([not r["has_grasp"] for r in recs]),
            }
        return out

    by = {}
    for key in ("intended_category", "affordance"):
        groups: dict[str, list[dict]] = {}
        for t in trials:
            groups.setdefault(str(t[key]), []).append(t)
        by[key] = {g: block(ts) for g, ts in sorted(groups.items())}
    return {"trials": len(trials), "overall": block(trials), "per_category": by["intended_category"],
            "per_affordance": by["affordance"]}
