"""grasp_node: affordance clouds in, ranked parallel-jaw grasps out (a thin shell on compass_grasp.planner).

Subscription (reliable, depth 10): /compass/affordance (compass_msgs/AffordanceCloud: cloud fields
x, y, z, affordance, instance; `scene` for collisions, may be empty).
Publications (reliable, depth 10), all with the input's stamp and its frame (or `output_frame`):
/compass/grasp_candidates (compass_msgs/GraspCandidateArray, best first), /compass/grasp_result
(compass_msgs/GraspResult: OK / NO_TARGET / NO_GRASP / ERROR with a reason), /grasp_pose
(geometry_msgs/PoseStamped, only when a grasp exists), /compass/grasp_markers
(visualization_msgs/MarkerArray: fingers and palm of the top `top_k_markers` grasps, and the
completion walls complete_to_plane assumed for the hidden side as one POINTS marker).
Subscription /compass/perception/rejected (compass_msgs/GraspResult, ERROR + reason): frames perception
refused (bad input, depth in the wrong unit); each is published on /compass/grasp_result for the current
intent and answers the GetGrasp requests waiting, so a refused frame reads as ERROR with its reason,
never as an abstention.
Service: /compass/get_grasp (compass_msgs/srv/GetGrasp): publishes the requested intent on /intent
(latched) when it is not the current one (`service_sets_intent`), so a request alone drives the stack;
then waits up to timeout_s (<= 0 or NaN: `service_timeout_s`; capped at `service_max_timeout_s`, so inf
and 1e12 are served) for a result for the requested intent computed after the request arrived and
answers with it; after the timeout it answers ERROR with the reason (an older result is never returned
as if new). The wait is asynchronous: it holds no executor thread, so any number of waiting requests
leave planning, status and shutdown running; more than `max_pending_requests` at once are answered
ERROR (busy) at once. Intents longer than `max_intent_chars` are refused; intents are logged with
control and bidi characters escaped.

Output frame: poses are in the cloud's frame unless `output_frame` names another frame; then
`output_from_input` = [x, y, z, qx, qy, qz, qw] is the static transform of the input frame in it
(p_out = R p_in + t), because tf2 is not available here. On a full ROS install with tf2_ros,
`use_tf: true` looks the transform up instead.

Only the latest cloud is processed, on a worker thread, so callbacks never wait for planning; clouds
superseded before processing are counted as dropped and the counts logged every `status_period` s.
Bad clouds (malformed PointCloud2, missing fields) give an ERROR result and a log line; the node keeps
running. Unknown or invalid parameters end the process with status 2.

A lifecycle node (compass_common.ros.node): the backend is built on configure and freed on cleanup; a
backend that cannot be built (the licensed AnyGrasp SDK missing) fails the configure transition and the
node stays up, unconfigured, logging why every `status_period` s. Only an active node publishes; clouds
that arrive while it is inactive are counted as ignored, and GetGrasp requests to a node that is not
active are answered ERROR with its state. A plain start configures and activates (parameter `autostart`).

Parameters: every GraspConfig setting under its flat name (backend, min_affordance, gripper.*,
antipodal.*, anygrasp.*, ...) and the node's own (output_frame, output_from_input, use_tf, use_scene,
top_k_markers, service_timeout_s, status_period); declared with descriptions and ranges below, validated
by `validate_parameters`, defaults in config/grasp_node.yaml. They are read once at start.
"""

from __future__ import annotations

import threading
import time
import traceback
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
from compass_common.ros import qos
from compass_common.ros.conversions import msg_to_cloud
from compass_common.ros.guards import check_intent, clamp_wait, printable
from compass_common.ros.node import CompassNode, ConfigureError, node_main
from compass_common.ros.params import check_values
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion, Vector3
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.task import Future
from rclpy.time import Time
from std_msgs.msg import ColorRGBA, Header, String
from visualization_msgs.msg import Marker, MarkerArray

from compass_common import topics
from compass_grasp.config import config_from_flat, config_to_flat
from compass_grasp.grasp_set import GraspSet, quaternion_to_rotation
from compass_grasp.planner import GraspBackend, GraspConfig, GraspDecision, make_backend, plan_grasps
from compass_msgs.msg import AffordanceCloud, GraspCandidate, GraspCandidateArray, GraspResult
from compass_msgs.srv import GetGrasp

NODE_NAME = "grasp_node"
MAX_INTENTS_KEPT = 64
SERVICE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE)

NODE_DEFAULTS: dict[str, object] = {
    "output_frame": "",
    "output_from_input": [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
    "use_tf": False,
    "use_scene": True,
    "top_k_markers": 5,
    "service_timeout_s": 2.0,
    "service_max_timeout_s": 60.0,
    "max_pending_requests": 16,
    "max_intent_chars": 300,
    "service_sets_intent": True,
    "status_period": 5.0,
}

_M = (0.0, 10.0)  # metres
# name -> (description, range): (low, high) for numbers (and every element of a number list), a tuple of
# strings for choices, or None.
PARAMETERS: dict[str, tuple[str, object]] = {
    "output_frame": ("frame of the published poses; empty = the cloud's frame", None),
    "output_from_input": ("static transform of the cloud's frame in output_frame: x y z qx qy qz qw", (-100.0, 100.0)),
    "use_tf": ("look the output transform up with tf2 (full ROS installs only)", None),
    "use_scene": ("use AffordanceCloud.scene (objects + table) for collision checks", None),
    "top_k_markers": ("grippers drawn in the MarkerArray (best first)", (0, 100)),
    "service_timeout_s": ("default wait (s) of /compass/get_grasp for a result of the asked intent", (0.0, 600.0)),
    "service_max_timeout_s": ("longest wait (s) a GetGrasp request may ask; larger (inf, 1e12) are capped",
                              (0.1, 3600.0)),
    "max_pending_requests": ("GetGrasp requests waiting at once; more are answered ERROR (busy)", (1, 10000)),
    "max_intent_chars": ("longest intent (characters) a GetGrasp request may carry", (1, 100000)),
    "service_sets_intent": ("a GetGrasp request for another intent than the current one publishes it on /intent", None),
    "status_period": ("seconds between status lines (cloud, result and drop counts)", (0.1, 3600.0)),
    "backend": ("grasp candidate generator", ("antipodal", "anygrasp")),
    "min_affordance": ("target's max affordance below this -> NO_TARGET (abstention)", (0.0, 0.999)),
    "min_grasp_affordance": ("grasps with affordance at the grasp not above this are dropped", (0.0, 0.999)),
    "confidence_exponent": ("grasps rank by confidence ** this x affordance (1: the paper's rule)", (0.01, 10.0)),
    "nms_translation": ("NMS: grasps closer than this (m) and nms_rotation_deg are duplicates", (0.0, 1.0)),
    "nms_rotation_deg": ("NMS: rotation threshold (deg)", (0.0, 180.0)),
    "max_grasps": ("at most this many candidates published", (1, 10000)),
    "min_target_points": ("targets with fewer points -> NO_GRASP", (2, 1000000)),
    "support_plane": ("known table plane a b c d (normal to the free side); zeros = estimate or none", (-100.0, 100.0)),
    "estimate_support_plane": ("fit the table plane (RANSAC) to scene points outside the objects", None),
    "plane_distance_threshold": ("RANSAC inlier distance (m)", (1e-5, 1.0)),
    "plane_min_inlier_fraction": ("share of leftover scene points the plane must explain", (0.01, 1.0)),
    "plane_clearance": ("gripper corners stay this far above the table (m)", (0.0, 1.0)),
    "min_approach_elevation_deg": ("approaches descend at least this angle towards the table", (0.0, 89.0)),
    "scene_merge_radius": ("scene points this close to an object belong to it (m)", (0.0, 1.0)),
    "complete_to_plane": ("single camera views: extrude the target's footprint to the table first", None),
    "completion_spacing": ("cell size / wall point spacing of that completion (m)", (0.0005, 0.05)),
    "completion_pair_depth": ("walls deeper than this under the seen top pair only with seen points (m)",
                              (0.0, 1.0)),
    "gripper.max_width": ("largest opening (m); Franka Hand 0.08", _M),
    "gripper.min_width": ("smallest contact distance (m)", _M),
    "gripper.width_margin": ("opening beyond the contact distance (m)", _M),
    "gripper.finger_length": ("finger length along the approach (m)", _M),
    "gripper.finger_width": ("finger extent along gripper z (m) = grasp height", _M),
    "gripper.finger_thickness": ("finger extent along the closing axis (m)", _M),
    "gripper.palm_depth": ("palm extent along the approach (m)", _M),
    "gripper.palm_width": ("palm extent along the closing axis (m)", _M),
    "gripper.palm_height": ("palm extent along gripper z (m)", _M),
    "antipodal.num_candidates": ("grasp poses sampled and checked per cloud", (1, 100000)),
    "antipodal.approaches_per_pair": ("approach directions per contact pair", (1, 64)),
    "antipodal.depths": ("finger depths tried per approach (m)", (0.0, 0.2)),
    "antipodal.min_depth": ("smallest depth when the table limits it (m)", (0.0, 0.2)),
    "antipodal.friction_coef": ("friction coefficient (cone half-angle atan(mu))", (0.01, 10.0)),
    "antipodal.anchor_oversampling": ("anchors drawn per needed pair", (1.0, 100.0)),
    "antipodal.affordance_bias": ("share of anchors drawn by affordance", (0.0, 1.0)),
    "antipodal.seed": ("random seed (same cloud + seed = same grasps)", (0, 2**31 - 1)),
    "antipodal.normal_radius": ("normal estimation radius (m)", (1e-4, 1.0)),
    "antipodal.normal_max_nn": ("normal estimation neighbours", (3, 1000)),
    "antipodal.normal_orientation": ("normal orientation", ("centroid", "camera")),
    "antipodal.camera_position": ("camera centre in the cloud frame (for 'camera')", (-100.0, 100.0)),
    "antipodal.orient_k": ("neighbours of the local orientation test", (3, 1000)),
    "antipodal.orient_tau": ("local orientation offset threshold (m)", (0.0, 1.0)),
    "antipodal.weight_antipodal": ("confidence weight of antipodality", (0.0, 1.0)),
    "antipodal.weight_support": ("confidence weight of contact support", (0.0, 1.0)),
    "antipodal.weight_clearance": ("confidence weight of clearance", (0.0, 1.0)),
    "antipodal.weight_centre": ("confidence weight of closeness to the object's centroid (torque)", (0.0, 1.0)),
    "antipodal.clearance_ref": ("clearance (m) at which the clearance term is 1", (1e-4, 1.0)),
    "antipodal.rim_grasps": ("also pinch a dish (a plate) over its lip (rim.py)", None),
    "antipodal.rim_max_wall_tilt_deg": ("a rim pinch needs the lip's inner wall this upright (deg from vertical)",
                                        (1.0, 90.0)),
    "antipodal.rim_hand_tilt_deg": ("a rim pinch turns this far about the lip's tangent, closing outwards and down "
                                    "(deg; 0: straight down)", (0.0, 80.0)),
    "anygrasp.checkpoint_path": ("AnyGrasp SDK checkpoint (licensed; backend anygrasp)", None),
    "anygrasp.max_gripper_width": ("SDK opening limit (m, <= 0.1)", (0.001, 0.1)),
    "anygrasp.gripper_height": ("SDK gripper height (m)", (0.001, 1.0)),
    "anygrasp.top_down_grasp": ("SDK: top-down grasps only", None),
    "anygrasp.workspace_margin": ("margin (m) around the target for the SDK's lims", (0.0, 10.0)),
    "anygrasp.apply_object_mask": ("SDK get_grasp flag", None),
    "anygrasp.dense_grasp": ("SDK get_grasp flag", None),
    "anygrasp.collision_detection": ("SDK get_grasp flag", None),
    "anygrasp.steering_argument": ("get_grasp keyword taking the affordance mask, if the SDK has one", None),
    "anygrasp.recheck_collisions": ("re-check SDK grasps with the project's collision model", None),
}


@dataclass(frozen=True)
class NodeSettings:
    """Validated settings: the planner's config and the node's own options."""

    grasp: GraspConfig
    output_frame: str
    output_rotation: np.ndarray  # (3, 3) input frame -> output frame
    output_translation: np.ndarray  # (3,)
    use_tf: bool
    use_scene: bool
    top_k_markers: int
    service_timeout_s: float
    service_max_timeout_s: float
    max_pending_requests: int
    max_intent_chars: int
    service_sets_intent: bool
    status_period: float


def default_parameters() -> dict[str, object]:
    """Every parameter's default: the node's own plus GraspConfig's (the one source of each)."""
    return {**NODE_DEFAULTS, **config_to_flat()}


def validate_parameters(values: dict[str, object]) -> NodeSettings:
    """Check parameter values (names, ranges, choices, consistency) -> NodeSettings; ValueError names the problem."""
    defaults = default_parameters()
    merged = {**defaults, **values}
    check_values(merged, PARAMETERS, defaults)
    transform = [float(v) for v in merged["output_from_input"]]
    if len(transform) != 7:
        raise ValueError(f"parameter 'output_from_input' must be x y z qx qy qz qw (7 numbers), got {transform}")
    quat = np.asarray(transform[3:])
    if np.linalg.norm(quat) < 1e-6:
        raise ValueError("parameter 'output_from_input' has a zero quaternion")
    if merged["use_tf"] and not merged["output_frame"]:
        raise ValueError("use_tf needs output_frame (the frame to look the transform up in)")
    try:
        grasp = config_from_flat({k: v for k, v in merged.items() if k not in NODE_DEFAULTS})
    except ValueError as exc:
        raise ValueError(f"invalid grasp settings: {exc}") from exc
    return NodeSettings(
        grasp=grasp,
        output_frame=str(merged["output_frame"]),
        output_rotation=quaternion_to_rotation(quat[None])[0],
        output_translation=np.asarray(transform[:3]),
        use_tf=bool(merged["use_tf"]),
        use_scene=bool(merged["use_scene"]),
        top_k_markers=int(merged["top_k_markers"]),
        service_timeout_s=float(merged["service_timeout_s"]),
        service_max_timeout_s=float(merged["service_max_timeout_s"]),
        max_pending_requests=int(merged["max_pending_requests"]),
        max_intent_chars=int(merged["max_intent_chars"]),
        service_sets_intent=bool(merged["service_sets_intent"]),
        status_period=float(merged["status_period"]),
    )


# --------------------------------------------------------------------------- message building (pure)

STATUS_CODES = {"ok": GraspResult.OK, "no_target": GraspResult.NO_TARGET, "no_grasp": GraspResult.NO_GRASP}


def _pose(translation: np.ndarray, quaternion: np.ndarray) -> Pose:
    return Pose(
        position=Point(x=float(translation[0]), y=float(translation[1]), z=float(translation[2])),
        orientation=Quaternion(
            x=float(quaternion[0]), y=float(quaternion[1]), z=float(quaternion[2]), w=float(quaternion[3])
        ),
    )


def candidates_of(grasps: GraspSet) -> list[GraspCandidate]:
    """GraspCandidate messages in the set's order."""
    poses = grasps.to_poses()
    return [
        GraspCandidate(
            pose=_pose(poses[k, :3], poses[k, 3:]),
            object_id=int(grasps.object_ids[k]),
            score=float(grasps.scores[k]),
            grasp_score=float(grasps.grasp_scores[k]),
            affordance=float(grasps.affordances[k]),
            width=float(grasps.widths[k]),
            height=float(grasps.heights[k]),
            depth=float(grasps.depths[k]),
        )
        for k in range(len(grasps))
    ]


#: Most completion wall points drawn in the marker array.
COMPLETION_MARKER_POINTS = 2000


def markers_of(
    header: Header, grasps: GraspSet, config: GraspConfig, top_k: int, completion: np.ndarray | None = None
) -> MarkerArray:
    """Fingers and palm of the best `top_k` grasps as CUBE markers (best opaque green, others fading).

    With `completion` ((K, 3) wall points complete_to_plane added, in the header's frame), one POINTS
    marker (namespace "completion", light blue) shows what the planner assumed about the hidden side,
    thinned to at most COMPLETION_MARKER_POINTS points (a display, not data: about 2.5 ms per 1000 points).
    """
    out = MarkerArray()
    out.markers.append(Marker(header=header, ns="grasps", id=0, action=Marker.DELETEALL))
    if completion is not None and len(completion):
        completion = completion[:: -(-len(completion) // COMPLETION_MARKER_POINTS)]
        out.markers.append(
            Marker(
                header=header,
                ns="completion",
                id=0,
                type=Marker.POINTS,
                action=Marker.ADD,
                pose=_pose(np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0])),
                scale=Vector3(x=0.003, y=0.003, z=0.0),
                color=ColorRGBA(r=0.3, g=0.7, b=1.0, a=0.8),
                points=[Point(x=float(x), y=float(y), z=float(z)) for x, y, z in completion],
            )
        )
    shown = grasps[: max(0, top_k)]
    if len(shown) == 0:
        return out
    centres, halves = config.gripper.boxes(shown.widths, shown.depths)
    quats = shown.quaternions()
    for k in range(len(shown)):
        rank = k / max(1, len(shown) - 1)
        color = ColorRGBA(r=float(rank), g=float(1.0 - 0.5 * rank), b=0.1, a=1.0 if k == 0 else 0.5)
        for part in range(3):  # left finger, right finger, palm
            centre = shown.translations[k] + shown.rotations[k] @ centres[k, part]
            size = 2 * halves[k, part]
            out.markers.append(
                Marker(
                    header=header,
                    ns="grasps",
                    id=1 + 3 * k + part,
                    type=Marker.CUBE,
                    action=Marker.ADD,
                    pose=_pose(centre, quats[k]),
                    scale=Vector3(x=float(size[0]), y=float(size[1]), z=float(size[2])),
                    color=color,
                )
            )
    return out


def result_of(
    header: Header, intent: str, decision: GraspDecision | None, labels: dict[int, str], error: str | None = None
) -> GraspResult:
    """GraspResult for a decision (or for an error when decision is None)."""
    if decision is None:
        return GraspResult(
            header=header,
            status=GraspResult.ERROR,
            reason=error or "error",
            intent=intent,
            target_instance=-1,
            has_grasp=False,
        )
    target = decision.target_instance if decision.status != "no_target" else -1
    result = GraspResult(
        header=header,
        status=STATUS_CODES[decision.status],
        reason=decision.reason,
        intent=intent,
        target_instance=int(target),
        target_label=labels.get(int(target), ""),
        has_grasp=decision.status == "ok",
    )
    if decision.status == "ok":
        result.grasp = candidates_of(decision.best_grasp)[0]
    return result


def replace_result(msg: GraspResult, intent: str) -> GraspResult:
    """A copy of an ERROR result from upstream, for `intent` (the header and reason kept)."""
    return GraspResult(header=msg.header, status=GraspResult.ERROR, reason=msg.reason or "frame rejected upstream",
                       intent=intent, target_instance=-1, has_grasp=False)


class GraspNode(CompassNode):
    """The grasp node (see the module docstring for topics, service and parameters)."""

    NAME = NODE_NAME
    NOT_RUNNING = "grasp planning is not running"

    def __init__(self) -> None:
        super().__init__(default_parameters(), PARAMETERS, validate_parameters)
        self.backend: GraspBackend | None = None
        self._tf_buffer = None
        self.counts = {
            "received": 0,
            "processed": 0,
            "ok": 0,
            "no_target": 0,
            "no_grasp": 0,
            "error": 0,
            "rejected_frames": 0,
            "requests": 0,
            "refused_requests": 0,
            "timeouts": 0,
        }
        # The service lives as long as the node, so a request to a node that is not active is answered
        # (ERROR, with the state and why) instead of waiting for a service that does not exist. Requests
        # wait asynchronously (a coroutine awaiting a future the worker or a timer completes), so they
        # hold no executor thread; their group is reentrant so requests and timeouts interleave freely.
        self._service_group = ReentrantCallbackGroup()
        # The default service queue (10) let a burst of 40 requests lose 6 in the middleware, unanswered and
        # unseen; 100 keeps them until the busy check answers the excess.
        self.create_service(GetGrasp, topics.GET_GRASP_SERVICE, self._on_get_grasp, qos_profile=SERVICE_QOS,
                            callback_group=self._service_group)
        self._waiting: list[tuple[str, Future]] = []  # (intent, future) of the GetGrasp requests waiting
        # The service alone can drive the stack: a request for a new intent is published on /intent.
        self._current_intent = ""
        # latest (sequence number, result) per intent, the MAX_INTENTS_KEPT most recent intents only: every
        # new intent on /intent would otherwise add an entry for ever
        self._results: OrderedDict[str, tuple[int, GraspResult]] = OrderedDict()
        self._sequence = 0
        self._results_cond = threading.Condition()

    def load(self) -> None:
        """Build the grasp backend (and the tf2 listener with use_tf); ConfigureError says what is missing."""
        try:
            self.backend = make_backend(self.settings.grasp)
        except (OSError, RuntimeError, ValueError) as exc:  # AnyGraspUnavailable is a RuntimeError
            raise ConfigureError(f"grasp backend '{self.settings.grasp.backend}' could not be built: {exc}") from exc
        if self.settings.use_tf:
            try:
                import tf2_ros  # noqa: PLC0415 - optional, only on full ROS installs
            except ImportError as exc:
                raise ConfigureError("use_tf is set but tf2_ros is not installed; set output_from_input instead"
                                     ) from exc
            self._tf_buffer = tf2_ros.Buffer()
            self._tf_listener = tf2_ros.TransformListener(self._tf_buffer, self)

    def release(self) -> None:
        """Drop the backend (and its models) and the tf2 listener."""
        self.backend = None
        self._tf_buffer = self._tf_listener = None

    def create_interfaces(self) -> None:
        """The result publishers and the /intent publisher; the affordance and rejected-frame subscriptions."""
        self.candidates_pub = self.publisher(GraspCandidateArray, topics.GRASP_CANDIDATES, qos.RESULTS)
        self.result_pub = self.publisher(GraspResult, topics.GRASP_RESULT, qos.RESULTS)
        self.pose_pub = self.publisher(PoseStamped, topics.GRASP_POSE, qos.RESULTS)
        self.markers_pub = self.publisher(MarkerArray, topics.GRASP_MARKERS, qos.RESULTS)
        self.intent_pub = self.publisher(String, topics.INTENT, qos.LATCHED)
        # The subscriptions only store or forward; planning runs on the worker thread.
        inputs = MutuallyExclusiveCallbackGroup()
        self.subscription(AffordanceCloud, topics.AFFORDANCE, self._on_cloud, qos.RESULTS,
                          callback_group=inputs, event_callbacks=self.lost.callbacks(topics.AFFORDANCE))
        self.subscription(GraspResult, topics.PERCEPTION_REJECTED, self._on_rejected, qos.RESULTS,
                          callback_group=inputs, event_callbacks=self.lost.callbacks(topics.PERCEPTION_REJECTED))

    def ready_line(self) -> str:
        """Backend, gripper, frame, input and output."""
        g = self.settings.grasp
        return (f"backend={g.backend} candidates={g.antipodal.num_candidates} max_width={g.gripper.max_width} m "
                f"frame={self.settings.output_frame or '<input>'} {topics.AFFORDANCE} -> {topics.GRASP_RESULT}")

    def on_deactivate(self, state):
        """Answer the waiting GetGrasp requests (ERROR: deactivated) before publishing stops."""
        with self._results_cond:
            for intent, waiter in self._waiting:
                self._finish(waiter, GraspResult(status=GraspResult.ERROR, intent=intent, target_instance=-1,
                                                 reason=f"{NODE_NAME} was deactivated while the request waited"))
        return super().on_deactivate(state)

    # ----------------------------------------------------------------------- processing

    def _on_cloud(self, msg: AffordanceCloud) -> None:
        if not self.accepting("affordance cloud"):
            return
        self.counts["received"] += 1
        self.worker.submit(msg)

    def _on_rejected(self, msg: GraspResult) -> None:
        """A frame perception refused: an ERROR result for the current intent and for every waiting request."""
        if not self.accepting("rejected frame"):
            return
        self.counts["rejected_frames"] += 1
        result = replace_result(msg, self._current_intent)
        self.result_pub.publish(result)
        with self._results_cond:
            self._sequence += 1
            if self._current_intent:
                self._keep(self._current_intent, result)
            for intent, waiter in self._waiting:
                self._finish(waiter, replace_result(msg, intent))

    def _output_transform(self, header: Header) -> tuple[Header, np.ndarray | None, np.ndarray | None]:
        """Header of the outputs and the rotation / translation into the output frame (None = identity)."""
        settings = self.settings
        if not settings.output_frame or settings.output_frame == header.frame_id:
            return header, None, None
        out = Header(stamp=header.stamp, frame_id=settings.output_frame)
        if self._tf_buffer is not None:
            tf = self._tf_buffer.lookup_transform(settings.output_frame, header.frame_id, Time())
            r, t = tf.transform.rotation, tf.transform.translation
            return out, quaternion_to_rotation(np.array([[r.x, r.y, r.z, r.w]]))[0], np.array([t.x, t.y, t.z])
        return out, settings.output_rotation, settings.output_translation

    def process(self, msg: AffordanceCloud) -> None:
        """Plan grasps on one affordance cloud and publish the decision."""
        header, intent = msg.header, msg.intent
        self._current_intent = intent.strip()
        labels = dict(zip((int(i) for i in msg.instance_ids), msg.instance_labels, strict=False))
        try:
            backend = self.backend
            if backend is None:
                raise RuntimeError("grasp planning is not running: the backend was released")
            cloud = msg_to_cloud(msg.cloud)
            if len(cloud["xyz"]) == 0:  # an empty cloud carries no fields: it is "nothing seen", not an error
                cloud.setdefault("affordance", np.zeros(0, np.float32))
                cloud.setdefault("instance", np.zeros(0, np.int32))
            for field in ("affordance", "instance"):
                if field not in cloud:
                    raise ValueError(f"AffordanceCloud.cloud has no '{field}' field (fields: {sorted(cloud)})")
            scene = None
            if self.settings.use_scene and msg.scene.width * msg.scene.height > 0:
                scene = msg_to_cloud(msg.scene)["xyz"]
            instance = cloud["instance"]
            if not np.issubdtype(instance.dtype, np.integer):
                instance = np.where(np.isfinite(instance), instance, -1).astype(np.int64)
            started = time.perf_counter()
            decision = plan_grasps(
                cloud["xyz"],
                cloud["affordance"],
                instance,
                int(msg.target_instance),
                scene,
                self.settings.grasp,
                backend=backend,
            )
            elapsed = time.perf_counter() - started
            out_header, rot, trans = self._output_transform(header)
            grasps = decision.grasps if rot is None else decision.grasps.transformed(rot, trans)
            decision.grasps = grasps
            walls = decision.completion if rot is None else decision.completion @ rot.T + trans
            result = result_of(out_header, intent, decision, labels)
            if not self.may_publish("grasp decision"):
                return
            self.candidates_pub.publish(
                GraspCandidateArray(header=out_header, intent=intent, candidates=candidates_of(grasps))
            )
            if decision.status == "ok":
                self.pose_pub.publish(PoseStamped(header=out_header, pose=result.grasp.pose))
            self.markers_pub.publish(
                markers_of(out_header, grasps, self.settings.grasp, self.settings.top_k_markers, walls)
            )
            self.counts[decision.status] += 1
            self.get_logger().info(f"'{printable(intent)}': {decision.reason} [{elapsed * 1000:.0f} ms]")
        except Exception as exc:  # noqa: BLE001 - one bad cloud must not stop the node
            self.counts["error"] += 1
            detail = str(exc) if isinstance(exc, ValueError | RuntimeError) else f"{exc}\n{traceback.format_exc()}"
            self.get_logger().error(f"cloud at {header.stamp.sec}.{header.stamp.nanosec:09d} failed: {detail}")
            result = result_of(header, intent, None, labels, error=f"grasp planning failed: {exc}")
        if not self.may_publish("grasp result"):
            return
        self.result_pub.publish(result)
        self.counts["processed"] += 1
        with self._results_cond:
            self._sequence += 1
            self._keep(intent.strip(), result)
            for waiting_for, waiter in self._waiting:
                if waiting_for == intent.strip():
                    self._finish(waiter, result)

    # ----------------------------------------------------------------------- service

    def _keep(self, intent: str, result: GraspResult) -> None:
        """Store the latest result of `intent` (call with _results_cond held), forgetting the oldest intents."""
        self._results[intent] = (self._sequence, result)
        self._results.move_to_end(intent)
        while len(self._results) > MAX_INTENTS_KEPT:
            self._results.popitem(last=False)

    def _finish(self, waiter: Future, result: GraspResult | None) -> None:
        """Complete a waiting request once (the worker, a rejected frame and its timer race for it).

        Call with _results_cond held. Completing the future from the worker thread wakes the executor
        through the done callback, which resumes the request's coroutine.
        """
        if not waiter.done():
            waiter.set_result(result)

    def _refuse(self, response: GetGrasp.Response, intent: str, reason: str) -> GetGrasp.Response:
        self.counts["refused_requests"] += 1
        self.get_logger().warning(f"GetGrasp '{printable(intent)}' refused: {reason}")
        response.result = GraspResult(status=GraspResult.ERROR, reason=f"request refused: {reason}",
                                      intent=intent[: self.settings.max_intent_chars], target_instance=-1)
        return response

    async def _on_get_grasp(self, request: GetGrasp.Request, response: GetGrasp.Response) -> GetGrasp.Response:
        self.counts["requests"] += 1
        settings = self.settings
        intent, refused = check_intent(request.intent, settings.max_intent_chars)
        if refused:
            return self._refuse(response, intent, refused)
        if not self.active:
            why = f" ({self.error})" if self.error else ""
            return self._refuse(response, intent, f"{NODE_NAME} is {self.state_label}, not active{why}")
        with self._results_cond:
            pending = len(self._waiting)
        if pending >= settings.max_pending_requests:
            return self._refuse(response, intent, f"busy: {pending} requests are already waiting "
                                                  f"(max_pending_requests {settings.max_pending_requests})")
        timeout, note = clamp_wait(float(request.timeout_s), settings.service_timeout_s,
                                   settings.service_max_timeout_s)
        if intent != self._current_intent and settings.service_sets_intent:
            self.intent_pub.publish(String(data=intent))
            self._current_intent = intent
        self.get_logger().info(f"GetGrasp '{printable(intent)}': waiting up to {timeout:.1f} s{note} for a new result")
        waiter = Future(executor=self.executor)
        waiter.add_done_callback(lambda _future: None)  # makes set_result wake the executor
        with self._results_cond:
            asked_at = self._sequence
            self._waiting.append((intent, waiter))

        def expire() -> None:
            with self._results_cond:
                self._finish(waiter, None)

        timer = self.create_timer(timeout, expire, callback_group=self._service_group)
        try:
            result = await waiter
        finally:
            self.destroy_timer(timer)
            with self._results_cond:
                self._waiting = [(i, w) for i, w in self._waiting if w is not waiter]
                latest = self._results.get(intent)
        if result is not None:
            response.result = result
            return response
        self.counts["timeouts"] += 1
        older = ""
        if latest is not None and latest[0] <= asked_at:
            stamp = latest[1].header.stamp
            older = f"; an older result for it (stamp {stamp.sec}.{stamp.nanosec:09d}) is not returned as new"
        known = ", ".join(f"'{printable(k, 40)}'" for k in self._results) or "none"
        response.result = GraspResult(
            status=GraspResult.ERROR,
            intent=intent,
            target_instance=-1,
            reason=f"timed out: no cloud for intent '{printable(intent)}' was processed within {timeout:.1f} s"
                   f"{note}{older} (intents seen: {known})",
        )
        return response

    def status_line(self) -> str:
        """Cloud, result, drop and GetGrasp counts."""
        c = self.counts
        return (f"clouds: received {c['received']}, processed {c['processed']}, dropped {self.superseded}; "
                f"results: ok {c['ok']}, no_target {c['no_target']}, no_grasp {c['no_grasp']}, error {c['error']}; "
                f"frames rejected upstream {c['rejected_frames']}; lost {self.lost.total}; GetGrasp: requests "
                f"{c['requests']}, refused {c['refused_requests']}, timed out {c['timeouts']}, "
                f"waiting {len(self._waiting)}")

    def destroy_node(self) -> None:
        """Answer the waiting requests, stop the worker, then the node."""
        with self._results_cond:
            for _intent, waiter in self._waiting:
                self._finish(waiter, None)
        super().destroy_node()


def main(args: list[str] | None = None) -> None:
    """Run the node (ros2 run compass_grasp grasp_node [--ros-args ...])."""
    # Service waits hold no thread; two threads let a service answer while a subscription callback runs.
    node_main(GraspNode, args,
              f"Compass grasp node: compass_msgs/AffordanceCloud on {topics.AFFORDANCE} (+ frames refused upstream "
              f"on {topics.PERCEPTION_REJECTED}) -> ranked grasps on "
              f"{topics.GRASP_CANDIDATES}, {topics.GRASP_RESULT}, {topics.GRASP_POSE}, {topics.GRASP_MARKERS}; "
              f"service {topics.GET_GRASP_SERVICE}.", default_parameters(), PARAMETERS, "config/grasp_node.yaml",
              threads=2)


if __name__ == "__main__":
    main()
