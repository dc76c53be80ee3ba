"""compass-demo: the stack on a rendered table recording; three intents, three answers, one picture.

1. Renders a benchmark composition into an RGB-D rosbag2 bag (compass-render-scene) unless it exists.
2. Starts compass-stack --processes (perception -> CompassNet -> grasp, a process each).
3. Replays the bag's camera topics in a loop (compass-bag play --loop) and publishes each intent of the
   recording on /intent, waiting for the grasp result of that intent: two intents that select different
   objects of a confusing pair, and one that nothing on the table affords (the stack must abstain).
4. Prints each decision, checks it against the recording's ground truth and writes demo.png: the scene
   with the affordance heat map and the chosen gripper, one panel per intent.
Every process runs with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST: nothing leaves this machine.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from compass_common.ros.node import BackgroundNode

from compass_bringup.paths import config_file

BIN = Path(sys.executable).parent


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.setdefault("ROS_DOMAIN_ID", str(40 + os.getpid() % 50))
    env.setdefault("ROS_LOG_DIR", tempfile.mkdtemp(prefix="compass_demo_log_"))
    env.setdefault("OMP_NUM_THREADS", "1")  # the nodes share the cores: no busy-waiting thread pools
    env["HF_HUB_OFFLINE"] = "1"
    if not env.get("FASTRTPS_DEFAULT_PROFILES_FILE"):  # whole images over shared memory, UDP on loopback only
        env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(config_file("fastdds_localhost.xml"))
    return env


class _Collector(BackgroundNode):
    """Latest messages per intent from the stack's outputs (rclpy in this process, own context)."""

    def __init__(self, domain_id: int):
        from compass_common.ros.qos import LATCHED, RESULTS
        from std_msgs.msg import String

        from compass_common import topics
        from compass_msgs.msg import AffordanceCloud, GraspResult

        super().__init__("compass_demo", domain_id)
        self.results: dict[str, object] = {}
        self.affordance: dict[str, object] = {}
        self.intent_pub = self.node.create_publisher(String, topics.INTENT, LATCHED)
        self.node.create_subscription(GraspResult, topics.GRASP_RESULT,
                                      lambda m: self.results.__setitem__(m.intent, m), RESULTS)
        self.node.create_subscription(AffordanceCloud, topics.AFFORDANCE,
                                      lambda m: self.affordance.__setitem__(m.intent, m), RESULTS)

    def ask(self, text: str, timeout: float) -> tuple[object, object]:
        """Publish an intent; wait for its GraspResult (and AffordanceCloud)."""
        from std_msgs.msg import String

        self.results.pop(text, None)
        self.intent_pub.publish(String(data=text))
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if text in self.results and text in self.affordance:
                return self.results[text], self.affordance[text]
            time.sleep(0.05)
        raise TimeoutError(f"no grasp result for intent {text!r} within {timeout:.0f} s")

    def wait_for_stack(self, timeout: float) -> None:
        """Wait until the stack's CompassNet node subscribes to /intent (discovery, no fixed sleep)."""
        deadline = time.monotonic() + timeout
        while self.intent_pub.get_subscription_count() == 0:
            if time.monotonic() > deadline:
                raise TimeoutError("the stack did not come up (no subscriber on /intent)")
            time.sleep(0.05)


def _stop(proc: subprocess.Popen) -> None:
    import signal

    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def grasp_object(result, gt, n_objects: int) -> tuple[int, float]:
    """Ground-truth object a grasp is on: the one nearest to its contacts (centre -+ width/2 along closing).

    Distances are to each object's whole surface (`surface_k` of ground_truth.npz; hidden faces included,
    since grasps planned from one view may hold a face the camera did not see), or to its visible points
    (`object_k`) in recordings without surfaces. Returns (instance, distance in metres from the nearer
    contact to that object).
    """
    from compass_grasp.grasp_set import quaternion_to_rotation

    p, q = result.grasp.pose.position, result.grasp.pose.orientation
    rot = quaternion_to_rotation(np.array([[q.x, q.y, q.z, q.w]]))[0]
    centre = np.array([p.x, p.y, p.z])
    contacts = centre + np.outer([-0.5, 0.5], rot[:, 1] * result.grasp.width)
    dists = []
    for k in range(n_objects):
        pts = gt[f"surface_{k}"] if f"surface_{k}" in gt else gt[f"object_{k}"]
        dists.append(min(float(np.linalg.norm(pts - c, axis=1).min()) for c in contacts) if len(pts) else np.inf)
    k = int(np.argmin(dists))
    return k, dists[k]


def _panel(rgb: np.ndarray, intr, result, affordance_msg, text: str, verdict: str) -> np.ndarray:
    from compass_common.ros.conversions import msg_to_cloud
    from compass_grasp.grasp_set import quaternion_to_rotation
    from compass_grasp.gripper import GripperConfig
    from compass_perception.visualize import draw_result

    cloud = msg_to_cloud(affordance_msg.cloud)
    grasp, boxes = None, None
    if result.has_grasp:
        p, q = result.grasp.pose.position, result.grasp.pose.orientation
        rot = quaternion_to_rotation(np.array([[q.x, q.y, q.z, q.w]]))[0]
        grasp = {"translation": np.array([p.x, p.y, p.z]), "rotation": rot}
        centres, halves = GripperConfig().boxes(np.array([result.grasp.width]), np.array([result.grasp.depth]))
        boxes = (centres[0], halves[0])
    title = f"{text}\n{verdict}"  # draw_result wraps long lines
    return draw_result(rgb, intr, cloud["xyz"], cloud.get("affordance", np.zeros(len(cloud["xyz"]))), title,
                       grasp, boxes)


def run_demo(out: Path, seed: int, timeout: float, checkpoint: str | None, text_path: str | None = None) -> dict:
    """Render (if needed), run the stack, ask every intent, write demo.png and summary.json.

    checkpoint / text_path override config/stack.yaml's compassnet_node `checkpoint` and
    `text_encoder_path` (the text encoder directory of a checkpoint trained with one outside the packages).
    """
    import cv2
    from compass_common.camera import Intrinsics

    from compass_common import topics
    from compass_msgs.msg import GraspResult

    out.mkdir(parents=True, exist_ok=True)
    bag = out / f"scene_seed{seed}"
    env = _env()
    if not (bag / "metadata.yaml").is_file():
        print(f"[demo] rendering a table scene into {bag}", flush=True)
        subprocess.run([str(BIN / "compass-render-scene"), "--out", str(bag), "--seed", str(seed)], check=True,
                       env=env)
    truth = json.loads((bag / "ground_truth.json").read_text())
    gt = np.load(bag / "ground_truth.npz")
    intr = Intrinsics(**truth["intrinsics"])
    params = config_file("stack.yaml")
    if checkpoint or text_path:
        import yaml

        doc = yaml.safe_load(params.read_text())
        node = doc.setdefault("compassnet_node", {"ros__parameters": {}})["ros__parameters"]
        if checkpoint:
            node["checkpoint"] = checkpoint
        if text_path:
            node["text_encoder_path"] = str(text_path)
        params = out / "stack_params.yaml"
        params.write_text(yaml.safe_dump(doc))
    log = open(out / "stack.log", "w")  # noqa: SIM115 - closed below
    print(f"[demo] starting compass-stack ({params}); log: {out / 'stack.log'}", flush=True)
    stack = subprocess.Popen([str(BIN / "compass-stack"), "--params", str(params), "--processes"], env=env,
                             stdout=log, stderr=subprocess.STDOUT)
    player = None
    collector = _Collector(int(env["ROS_DOMAIN_ID"]))
    answers = []
    try:
        collector.wait_for_stack(timeout)
        player = subprocess.Popen([str(BIN / "compass-bag"), "play", str(bag), "--loop", "--topics",
                                   topics.COLOR_IMAGE, topics.CAMERA_INFO, topics.DEPTH_IMAGE], env=env,
                                  stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
        for intent in truth["intents"]:
            t0 = time.monotonic()
            result, aff = collector.ask(intent["text"], timeout)
            elapsed = time.monotonic() - t0
            expected = intent["target_instance"]
            expected_name = truth["objects"][expected]["category"] if expected >= 0 else "abstain"
            if result.has_grasp:
                p = result.grasp.pose.position
                k, dist = grasp_object(result, gt, len(truth["objects"]))
                chosen = truth["objects"][k]["category"]
                verdict = (f"grasp on {chosen} at ({p.x:.3f}, {p.y:.3f}, {p.z:.3f}) m, width "
                           f"{result.grasp.width * 100:.1f} cm, score {result.grasp.score:.2f}")
                correct = k == expected and dist < 0.015
            else:
                chosen = "abstain" if result.status == GraspResult.NO_TARGET else "no grasp"
                verdict = f"{chosen}: {result.reason}"
                correct = expected < 0 and result.status == GraspResult.NO_TARGET
            mark = "correct" if correct else f"WRONG, expected {expected_name}"
            print(f"[demo] {intent['text']!r}\n       -> {verdict}  [{mark}, {elapsed:.1f} s]", flush=True)
            answers.append({"intent": intent["text"], "expected": expected_name, "chosen": chosen,
                            "status": int(result.status), "reason": result.reason, "correct": bool(correct),
                            "seconds": round(elapsed, 2),
                            "panel": _panel(gt["rgb"], intr, result, aff, intent["text"], f"-> {chosen} [{mark}]")})
    finally:
        collector.close()
        if player is not None:
            _stop(player)
        _stop(stack)
        log.close()
    picture = np.concatenate([a.pop("panel") for a in answers], axis=1)
    cv2.imwrite(str(out / "demo.png"), cv2.cvtColor(picture, cv2.COLOR_RGB2BGR))
    summary = {"bag": str(bag), "pair": truth["composition"]["pair"],
               "objects": [o["category"] for o in truth["objects"]], "answers": answers,
               "correct": sum(a["correct"] for a in answers), "picture": str(out / "demo.png")}
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    print(f"[demo] {summary['correct']}/{len(answers)} decisions match the ground truth; picture: {out / 'demo.png'}")
    return summary


def main(argv: list[str] | None = None) -> int:
    """Entry point of compass-demo."""
    p = argparse.ArgumentParser(prog="compass-demo", description=__doc__.split("\n")[0])
    p.add_argument("--out", type=Path, default=Path("out/demo"), help="output folder (default out/demo)")
    # seed 3 is a jar, a vase and a remote control; how the stack does on other scenes (it is wrong on
    # some) is measured by benchmarks/bench_stack_agreement.py and reported in docs/stack.md
    p.add_argument("--seed", type=int, default=3, help="scene seed (default 3; see docs/stack.md for others)")
    p.add_argument("--timeout", type=float, default=120.0, help="seconds to wait for each answer (default 120)")
    p.add_argument("--checkpoint", help="CompassNet checkpoint directory (default: the shipped one)")
    p.add_argument("--text-path", help="text encoder directory of a checkpoint trained with one outside the "
                   "packages (text.kind hf)")
    args = p.parse_args(sys.argv[1:] if argv is None else argv)
    summary = run_demo(args.out, args.seed, args.timeout, args.checkpoint, args.text_path)
    return 0 if summary["answers"] else 1


if __name__ == "__main__":
    sys.exit(main())
