"""Named QoS profiles, chosen once for the whole stack."""

from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)

# Camera streams: best effort, keep the last few; a late frame is worth less than a fresh one.
SENSOR = qos_profile_sensor_data
# Results between the stack's nodes: reliable, a short queue (nodes process only the latest anyway).
RESULTS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE)
# The intent: latched, so a node that starts later still gets the last intent.
LATCHED = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)


def profile(reliable: bool, transient_local: bool, depth: int = 10) -> QoSProfile:
    """A keep-last profile from the two policies a bag records per topic."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if transient_local else DurabilityPolicy.VOLATILE,
    )
