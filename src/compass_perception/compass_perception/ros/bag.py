"""`compass-bag`: play, record and describe rosbag2 bags (there is no `ros2 bag` in a wheels-only install).

The bags are real rosbag2 bags (mcap, Jazzy typestore with compass_msgs registered), so `ros2 bag`
on a full ROS install reads what this records and this plays what `ros2 bag record` writes.
Playback publishes the recorded CDR bytes unchanged (no decode/encode), keeps the recorded timing scaled
by --rate, uses the QoS each topic was recorded with, and waits for subscribers before it starts.
"""

from __future__ import annotations

import argparse
import importlib
import json
import signal
import sys
import time
from dataclasses import asdict
from pathlib import Path

from compass_perception import bagfile


def _message_class(msgtype: str):
    pkg, kind, name = msgtype.split("/")
    try:
        return getattr(importlib.import_module(f"{pkg}.{kind}"), name)
    except (ImportError, AttributeError) as exc:
        raise SystemExit(f"compass-bag: message type {msgtype} is not importable here ({exc})") from exc


def _log(quiet: bool, text: str) -> None:
    if not quiet:
        print(f"[compass-bag] {text}", flush=True)


def _raise_interrupt(*_args) -> None:
    raise KeyboardInterrupt


# --------------------------------------------------------------------------- play


def play(
    path: Path,
    rate: float = 1.0,
    loop: bool = False,
    topics: list[str] | None = None,
    wait_timeout: float = 30.0,
    quiet: bool = False,
    min_subscribers: dict[str, int] | None = None,
) -> dict:
    """Publish the bag's messages with their recorded timing; return counts per topic.

    Playback starts when every topic has a subscriber, and a topic named in `min_subscribers` at least
    that many (so a listener that joined last, e.g. a latency probe beside the stack, misses nothing),
    or after `wait_timeout` seconds.
    """
    import rclpy
    from compass_common.ros.dds import init_rclpy
    from compass_common.ros.qos import profile
    from rclpy.duration import Duration

    if rate <= 0:
        raise SystemExit("compass-bag: --rate must be > 0")
    summary = bagfile.summarize(path)
    chosen = [t for t in summary.topics if topics is None or t.name in topics]
    missing = sorted(set(topics or []) - {t.name for t in summary.topics})
    if missing:
        raise SystemExit(f"compass-bag: topics not in {path}: {', '.join(missing)}")
    if not chosen:
        raise SystemExit(f"compass-bag: {path} has no messages to play")

    context = rclpy.Context()
    init_rclpy(context=context)
    node = rclpy.create_node("compass_bag_player", context=context)
    publishers = {}
    for topic in chosen:
        qos = profile(topic.reliable, topic.transient_local, depth=1 if topic.transient_local else 10)
        publishers[topic.name] = node.create_publisher(_message_class(topic.msgtype), topic.name, qos)
    unknown = sorted(set(min_subscribers or {}) - set(publishers))
    if unknown:
        raise SystemExit(f"compass-bag: --min-subscribers names topics not played: {', '.join(unknown)}")
    need = {name: max(1, (min_subscribers or {}).get(name, 1)) for name in publishers}
    counts = dict.fromkeys(publishers, 0)
    signal.signal(signal.SIGTERM, _raise_interrupt)
    try:
        deadline = time.monotonic() + wait_timeout

        def lonely() -> list[str]:
            return [name for name, p in publishers.items() if p.get_subscription_count() < need[name]]

        while time.monotonic() < deadline and lonely():
            time.sleep(0.02)  # polling discovery state, bounded by the timeout
        if lonely():
            _log(quiet, f"too few subscribers after {wait_timeout:.0f} s on {', '.join(lonely())}; playing anyway")
        _log(quiet, f"playing {path} ({summary.message_count} messages, {summary.duration_s:.2f} s) at rate {rate}")
        while True:
            t0_bag = None
            t0_wall = time.monotonic()
            for connection, timestamp, data in bagfile.read_messages(path, list(publishers)):
                if t0_bag is None:
                    t0_bag = timestamp
                delay = t0_wall + (timestamp - t0_bag) / 1e9 / rate - time.monotonic()
                if delay > 0:
                    time.sleep(delay)  # playback timing, not a discovery wait
                publishers[connection.topic].publish(bytes(data))
                counts[connection.topic] += 1
            if not loop:
                break
        for name, pub in publishers.items():
            if not pub.wait_for_all_acked(Duration(seconds=5.0)):
                _log(quiet, f"not every subscriber acknowledged the last messages on {name}")
    except KeyboardInterrupt:
        _log(quiet, "interrupted")
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    _log(quiet, "published " + ", ".join(f"{name}: {n}" for name, n in counts.items()))
    return {"bag": str(path), "rate": rate, "published": counts}


# --------------------------------------------------------------------------- record


def record(
    out: Path,
    topics: list[str],
    duration: float | None = None,
    max_messages: int | None = None,
    storage: str = "mcap",
    quiet: bool = False,
) -> dict:
    """Record `topics` into a new bag until SIGINT/SIGTERM, `duration` seconds or `max_messages` messages.

    A topic is subscribed as soon as a publisher of it is discovered (its type and QoS come from the
    publishers), so recording can start before the publishers do.
    """
    import rclpy
    from compass_common.ros.dds import init_rclpy
    from compass_common.ros.qos import profile
    from rclpy.executors import SingleThreadedExecutor

    if not topics:
        raise SystemExit("compass-bag record: give at least one topic with --topics")
    writer = bagfile.BagWriter(out, storage=storage)
    context = rclpy.Context()
    init_rclpy(context=context)
    node = rclpy.create_node("compass_bag_recorder", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    counts = dict.fromkeys(topics, 0)
    subscriptions = {}
    total = [0]

    def on_message(topic: str, data: bytes) -> None:
        writer.write_raw(topic, time.time_ns(), data)
        counts[topic] += 1
        total[0] += 1

    def discover() -> None:
        types = dict(node.get_topic_names_and_types())
        for topic in topics:
            if topic in subscriptions or topic not in types:
                continue
            infos = node.get_publishers_info_by_topic(topic)
            if not infos:
                continue
            reliable = all(i.qos_profile.reliability.name == "RELIABLE" for i in infos)
            transient = all(i.qos_profile.durability.name == "TRANSIENT_LOCAL" for i in infos)
            msgtype = types[topic][0]
            writer.add_topic(topic, msgtype, bagfile.make_qos(reliable, transient))
            subscriptions[topic] = node.create_subscription(
                _message_class(msgtype),
                topic,
                lambda data, t=topic: on_message(t, data),
                profile(reliable, transient, depth=100),
                raw=True,
            )
            _log(quiet, f"recording {topic} ({msgtype}, {'reliable' if reliable else 'best effort'}"
                        f"{', transient local' if transient else ''})")

    node.create_timer(0.1, discover)
    signal.signal(signal.SIGTERM, _raise_interrupt)
    start = time.monotonic()
    _log(quiet, f"waiting for publishers of {', '.join(topics)}; writing {out}")
    try:
        while context.ok():
            executor.spin_once(timeout_sec=0.05)
            if duration is not None and time.monotonic() - start >= duration:
                break
            if max_messages is not None and total[0] >= max_messages:
                break
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        writer.close()
    _log(quiet, f"wrote {out}: " + ", ".join(f"{name}: {n}" for name, n in counts.items()))
    return {"bag": str(out), "recorded": counts}


# --------------------------------------------------------------------------- CLI


def _format_info(summary: bagfile.BagSummary) -> str:
    lines = [
        f"bag:       {summary.path}",
        f"storage:   {summary.storage}",
        f"duration:  {summary.duration_s:.3f} s",
        f"messages:  {summary.message_count}",
        "topics:",
    ]
    width = max((len(t.name) for t in summary.topics), default=0)
    for t in summary.topics:
        qos = ("reliable" if t.reliable else "best_effort") + (", transient_local" if t.transient_local else "")
        lines.append(f"  {t.name:<{width}}  {t.count:>6}  {t.msgtype}  [{qos}]")
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    """Argument parser of compass-bag."""
    parser = argparse.ArgumentParser(prog="compass-bag", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("play", help="publish a bag's messages with their recorded timing")
    p.add_argument("bag", type=Path, help="bag folder (with metadata.yaml)")
    p.add_argument("--rate", type=float, default=1.0, help="playback speed factor (default 1.0)")
    p.add_argument("--loop", action="store_true", help="play again from the start until interrupted")
    p.add_argument("--topics", nargs="+", help="play only these topics (default: all)")
    p.add_argument("--wait-timeout", type=float, default=30.0,
                   help="seconds to wait for a subscriber on every topic before starting (default 30)")
    p.add_argument("--min-subscribers", nargs="+", default=[], metavar="TOPIC=N",
                   help="wait for at least N subscribers on TOPIC (default 1 on every topic)")
    p.add_argument("--json", action="store_true", help="print the published counts as JSON")

    r = sub.add_parser("record", help="record topics into a new rosbag2 bag")
    r.add_argument("out", type=Path, help="new bag folder to create")
    r.add_argument("--topics", nargs="+", required=True, help="topics to record")
    r.add_argument("--duration", type=float, help="stop after this many seconds")
    r.add_argument("--max-messages", type=int, help="stop after this many messages in total")
    r.add_argument("--storage", choices=["mcap", "sqlite3"], default="mcap", help="storage plugin (default mcap)")
    r.add_argument("--json", action="store_true", help="print the recorded counts as JSON")

    i = sub.add_parser("info", help="describe a bag")
    i.add_argument("bag", type=Path, help="bag folder (with metadata.yaml)")
    i.add_argument("--json", action="store_true", help="print as JSON")
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of compass-bag."""
    args = build_parser().parse_args(sys.argv[1:] if argv is None else argv)
    if args.command == "info":
        if not (args.bag / "metadata.yaml").is_file():
            raise SystemExit(f"compass-bag: {args.bag} is not a rosbag2 bag (no metadata.yaml)")
        summary = bagfile.summarize(args.bag)
        if args.json:
            print(json.dumps({**asdict(summary), "duration_s": summary.duration_s}, indent=2))
        else:
            print(_format_info(summary))
        return 0
    if args.command == "play":
        if not (args.bag / "metadata.yaml").is_file():
            raise SystemExit(f"compass-bag: {args.bag} is not a rosbag2 bag (no metadata.yaml)")
        need = {}
        for item in args.min_subscribers:
            topic, _, n = item.rpartition("=")
            if not topic or not n.isdigit():
                raise SystemExit(f"compass-bag: --min-subscribers takes TOPIC=N, got {item!r}")
            need[topic] = int(n)
        result = play(args.bag, args.rate, args.loop, args.topics, args.wait_timeout, quiet=args.json,
                      min_subscribers=need)
    else:
        result = record(args.out, args.topics, args.duration, args.max_messages, args.storage, quiet=args.json)
    if args.json:
        print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
