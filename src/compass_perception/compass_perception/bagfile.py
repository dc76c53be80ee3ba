"""rosbag2 files without ROS: the Jazzy typestore with compass_msgs registered, and bag summaries.

Bags are real rosbag2 bags (mcap by default) written and read with `rosbags`, so `ros2 bag play` on a
ROS install reads them. Used by the `compass-bag` tool and by the scene renderer.
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import yaml
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

COMPASS_MSGS = "compass_msgs"
_REPO_MSG_DIR = Path(__file__).resolve().parents[2] / "compass_msgs" / "msg"


def compass_msg_dir() -> Path:
    """Folder with compass_msgs' .msg files: the installed share folder, else the source tree."""
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p] + [sys.prefix]
    for prefix in prefixes:
        candidate = Path(prefix) / "share" / COMPASS_MSGS / "msg"
        if candidate.is_dir():
            return candidate
    if _REPO_MSG_DIR.is_dir():
        return _REPO_MSG_DIR
    raise FileNotFoundError(
        f"compass_msgs .msg files not found under {prefixes} or {_REPO_MSG_DIR}; run `make setup`"
    )


@lru_cache(maxsize=1)
def typestore():
    """The ROS 2 Jazzy typestore with every compass_msgs message registered."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for path in sorted(compass_msg_dir().glob("*.msg")):
        types.update(get_types_from_msg(path.read_text(), f"{COMPASS_MSGS}/msg/{path.stem}"))
    store.register(types)
    return store


_NO_TIME = QosTime(sec=2147483647, nsec=4294967295)  # rosbag2's "infinite" duration


def make_qos(reliable: bool = True, transient_local: bool = False, depth: int = 10) -> Qos:
    """A rosbags QoS record for a connection's offered_qos_profiles."""
    return Qos(
        history=QosHistory.KEEP_LAST,
        depth=depth,
        reliability=QosReliability.RELIABLE if reliable else QosReliability.BEST_EFFORT,
        durability=QosDurability.TRANSIENT_LOCAL if transient_local else QosDurability.VOLATILE,
        deadline=_NO_TIME,
        lifespan=_NO_TIME,
        liveliness=QosLiveliness.AUTOMATIC,
        liveliness_lease_duration=_NO_TIME,
        avoid_ros_namespace_conventions=False,
    )


class BagWriter:
    """Write messages (rosbags dataclass objects or raw CDR bytes) to a new rosbag2 bag."""

    def __init__(self, path: str | Path, storage: str = "mcap"):
        path = Path(path)
        if path.exists():
            raise FileExistsError(f"bag {path} already exists; choose another path or delete it")
        plugin = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}[storage]
        self.store = typestore()
        self._writer = Writer(path, version=9, storage_plugin=plugin)
        self._writer.open()
        self._connections: dict[str, object] = {}

    def add_topic(self, topic: str, msgtype: str, qos: Qos | None = None) -> None:
        """Declare a topic; msgtype like 'sensor_msgs/msg/Image'."""
        if topic in self._connections:
            return
        self._connections[topic] = self._writer.add_connection(
            topic, msgtype, typestore=self.store, offered_qos_profiles=[qos or make_qos()]
        )

    def write(self, topic: str, timestamp_ns: int, message) -> None:
        """Serialise and write a rosbags message object at the receive time `timestamp_ns`."""
        conn = self._connections[topic]
        self._writer.write(conn, int(timestamp_ns), self.store.serialize_cdr(message, conn.msgtype))

    def write_raw(self, topic: str, timestamp_ns: int, data: bytes) -> None:
        """Write already serialised CDR bytes (as received by a raw rclpy subscription)."""
        self._writer.write(self._connections[topic], int(timestamp_ns), data)

    def close(self) -> None:
        """Finish the bag (writes metadata.yaml)."""
        self._writer.close()

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


@dataclass
class TopicSummary:
    """One topic of a bag."""

    name: str
    msgtype: str
    count: int
    reliable: bool = True
    transient_local: bool = False


@dataclass
class BagSummary:
    """What `compass-bag info` prints."""

    path: str
    storage: str
    start_ns: int
    end_ns: int
    message_count: int
    topics: list[TopicSummary] = field(default_factory=list)

    @property
    def duration_s(self) -> float:
        """Seconds between the first and the last message."""
        return (self.end_ns - self.start_ns) / 1e9 if self.message_count else 0.0


def connection_qos(connection) -> tuple[bool, bool]:
    """(reliable, transient_local) that the bag recorded for a connection (defaults: reliable, volatile)."""
    profiles = getattr(connection.ext, "offered_qos_profiles", None) or []
    if not profiles:
        return True, False
    first = profiles[0]
    return first.reliability != QosReliability.BEST_EFFORT, first.durability == QosDurability.TRANSIENT_LOCAL


def summarize(path: str | Path) -> BagSummary:
    """Read a bag's metadata into a BagSummary."""
    with Reader(Path(path)) as reader:
        topics = []
        for conn in reader.connections:
            reliable, transient = connection_qos(conn)
            topics.append(TopicSummary(conn.topic, conn.msgtype, conn.msgcount, reliable, transient))
        meta = yaml.safe_load((Path(path) / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        storage = str(meta.get("storage_identifier", "unknown"))
        return BagSummary(
            path=str(path),
            storage=storage,
            start_ns=reader.start_time if reader.message_count else 0,
            end_ns=reader.end_time if reader.message_count else 0,
            message_count=reader.message_count,
            topics=topics,
        )


def read_messages(path: str | Path, topics: list[str] | None = None):
    """Yield (connection, timestamp_ns, raw CDR bytes) in time order, optionally only some topics."""
    with Reader(Path(path)) as reader:
        conns = [c for c in reader.connections if topics is None or c.topic in topics]
        yield from reader.messages(connections=conns)
