"""compass-stack: perception_node, compassnet_node and grasp_node in one process on one executor.

The same nodes as three `ros2 run` processes (or launch/compass.launch.py), with the same parameter
file. One process saves two DDS participants and the copies of the message data between them; the
executor is multi-threaded and each node keeps its inference on a worker thread of its own. The three
stages then share one Python interpreter lock, though: `--processes` starts each node in a process of
its own instead (on the 2-core machine it cut the image-to-grasp latency p50 from 2.1 s to 0.58 s,
benchmarks/bench_stack_latency.py), at the price of three participants.

A parameter file with a section for another node than these three (a misspelled node name), or a node
that refuses its parameters (unknown key, value out of range), stops the start with exit status 2.
SIGINT and SIGTERM end the stack within about 2 s in every state (with --processes: SIGINT to each
node, SIGTERM after 1.5 s, SIGKILL after 0.5 s more).
"""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

import rclpy
from compass_common.ros.dds import init_rclpy
from compass_common.ros.node import exit_now
from compass_common.ros.params import EXIT_BAD_PARAMETERS, ParameterError
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.utilities import remove_ros_args

from compass_bringup.paths import config_file

DEFAULT_PARAMS = config_file("stack.yaml")


def build_parser() -> argparse.ArgumentParser:
    """Argument parser of compass-stack (ROS arguments after --ros-args are passed through)."""
    p = argparse.ArgumentParser(prog="compass-stack", description=__doc__.split("\n")[0])
    p.add_argument("--params", type=Path, default=DEFAULT_PARAMS,
                   help="ROS parameter file with perception_node / compassnet_node / grasp_node sections "
                        "(default config/stack.yaml)")
    p.add_argument("--threads", type=int, default=6, help="executor threads (default 6)")
    p.add_argument("--processes", action="store_true",
                   help="run each node in a process of its own (no shared interpreter lock; lower latency)")
    return p


NODE_NAMES = ("perception_node", "compassnet_node", "grasp_node")
NODE_MODULES = ("compass_perception.ros.perception_node", "compass_perception.ros.compassnet_node",
                "compass_grasp.ros.grasp_node")


def check_sections(params: Path) -> None:
    """Refuse a parameter file whose top-level sections name no node of the stack (e.g. 'percepton_node')."""
    import yaml

    try:
        data = yaml.safe_load(params.read_text()) or {}
    except yaml.YAMLError as exc:
        raise SystemExit(f"compass-stack: parameter file {params} is not valid YAML: {exc}") from exc
    if not isinstance(data, dict):
        raise SystemExit(f"compass-stack: parameter file {params} must map node names to sections")
    unknown = sorted(str(k) for k in data if str(k).lstrip("/") not in NODE_NAMES and k != "/**")
    if unknown:
        print(f"compass-stack: parameter file {params} has section(s) for unknown node(s) {unknown}; "
              f"the stack's nodes are {list(NODE_NAMES)}", file=sys.stderr)
        raise SystemExit(EXIT_BAD_PARAMETERS)


def run_processes(params: Path, ros_args: list[str]) -> int:
    """Start the three nodes as child processes; stop them all when one exits or on Ctrl-C / SIGTERM."""
    import subprocess
    import time

    procs = [subprocess.Popen([sys.executable, "-m", module, "--ros-args", "--params-file", str(params),
                               *ros_args]) for module in NODE_MODULES]
    print(f"compass stack running with {params}: 3 processes "
          f"({', '.join(str(p.pid) for p in procs)})", flush=True)

    def stop(*_args) -> None:
        raise KeyboardInterrupt

    # Both explicitly: a shell that starts us in the background hands SIGINT down as ignored.
    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    code = 0
    try:
        while all(p.poll() is None for p in procs):
            time.sleep(0.2)  # supervising children, not waiting for discovery
        code = next(p.returncode for p in procs if p.poll() is not None)
    except KeyboardInterrupt:
        pass
    finally:
        for sig, grace in ((signal.SIGINT, 1.5), (signal.SIGTERM, 0.5), (signal.SIGKILL, 5.0)):  # escalate
            for p in procs:
                if p.poll() is None:
                    p.send_signal(sig)
            deadline = time.monotonic() + grace
            while any(p.poll() is None for p in procs) and time.monotonic() < deadline:
                time.sleep(0.1)
            if all(p.poll() is not None for p in procs):
                break
    return code


def main(argv: list[str] | None = None) -> int:
    """Run the three nodes until Ctrl-C or SIGTERM."""
    argv = list(sys.argv if argv is None else argv)
    args = build_parser().parse_args(remove_ros_args(argv)[1:])
    if not args.params.is_file():
        raise SystemExit(f"compass-stack: parameter file {args.params} not found")
    if args.threads < 3:
        raise SystemExit("compass-stack: --threads must be >= 3 (one per node at least)")
    check_sections(args.params)
    ros_args = argv[argv.index("--ros-args") + 1:] if "--ros-args" in argv else []
    if args.processes:
        return run_processes(args.params, ros_args)
    init_rclpy(args=[argv[0], "--ros-args", "--params-file", str(args.params), *ros_args])

    from compass_grasp.ros.grasp_node import GraspNode
    from compass_perception.ros.compassnet_node import CompassNetNode
    from compass_perception.ros.perception_node import PerceptionNode

    signal.signal(signal.SIGTERM, lambda *_: rclpy.try_shutdown())
    nodes = []
    try:
        for make in (PerceptionNode, CompassNetNode, GraspNode):
            nodes.append(make())
    except ParameterError:  # the node logged why
        for node in reversed(nodes):
            node.destroy_node()
        rclpy.try_shutdown()
        return EXIT_BAD_PARAMETERS
    executor = MultiThreadedExecutor(num_threads=args.threads)
    for node in nodes:
        executor.add_node(node)
        node.start()  # configure and activate (each node's autostart parameter)
    nodes[0].get_logger().info(f"compass stack running with {args.params}: "
                               + ", ".join(n.get_name() for n in nodes))
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for node in nodes:  # tell every worker to stop first, so their items in progress end in parallel
            node.stop_worker(timeout=0.0)
        for node in reversed(nodes):
            node.destroy_node()
        rclpy.try_shutdown()
    exit_now(0)
    return 0


if __name__ == "__main__":
    sys.exit(main())
