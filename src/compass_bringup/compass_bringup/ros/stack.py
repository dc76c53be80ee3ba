"""compass-stack: perception_node, compassnet_node and grasp_node in one process on one executor.

The same nodes as three `ros2 run` processes (or launch/compass.launch.py), with the same parameter
file; one process saves two DDS participants and two copies of the message data on a small machine.
The executor is multi-threaded: each node keeps its inference on its own worker thread, so the
callbacks of one node never wait for another node's inference.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import rclpy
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
    return p


def main(argv: list[str] | None = None) -> int:
    """Run the three nodes until Ctrl-C or SIGTERM."""
    argv = list(sys.argv if argv is None else argv)
    args = build_parser().parse_args(remove_ros_args(argv)[1:])
    if not args.params.is_file():
        raise SystemExit(f"compass-stack: parameter file {args.params} not found")
    if args.threads < 3:
        raise SystemExit("compass-stack: --threads must be >= 3 (one per node at least)")
    ros_args = argv[argv.index("--ros-args") + 1:] if "--ros-args" in argv else []
    rclpy.init(args=[argv[0], "--ros-args", "--params-file", str(args.params), *ros_args])

    import signal

    from compass_grasp.ros.grasp_node import GraspNode
    from compass_perception.ros.compassnet_node import CompassNetNode
    from compass_perception.ros.perception_node import PerceptionNode

    signal.signal(signal.SIGTERM, lambda *_: rclpy.try_shutdown())
    nodes = [PerceptionNode(), CompassNetNode(), GraspNode()]
    executor = MultiThreadedExecutor(num_threads=args.threads)
    for node in nodes:
        executor.add_node(node)
    nodes[0].get_logger().info(f"compass stack running with {args.params}: "
                               + ", ".join(n.get_name() for n in nodes))
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for node in reversed(nodes):
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
