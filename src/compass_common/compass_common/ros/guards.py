"""Guards for what comes in from the ROS graph: intent text, service timeouts, lost messages, sample sizes."""

from __future__ import annotations

import math
import os
import re
import time
import unicodedata

from rclpy.event_handler import SubscriptionEventCallbacks


def printable(text: str, limit: int = 80) -> str:
    """`text` safe for one log line: control, format (bidi) and separator characters escaped, cut at `limit`."""
    out = []
    for ch in text[:limit]:
        if unicodedata.category(ch) in ("Cc", "Cf", "Cs", "Co", "Cn", "Zl", "Zp"):
            out.append(ch.encode("unicode_escape", "backslashreplace").decode("ascii"))
        else:
            out.append(ch)
    shown = "".join(out)
    return shown + f"... ({len(text)} characters)" if len(text) > limit else shown


def check_intent(text: str, max_chars: int) -> tuple[str, str | None]:
    """(stripped intent, None) or (stripped intent, why it is refused): empty, or longer than `max_chars`."""
    intent = text.strip()
    if not intent:
        return intent, "the intent is empty"
    if len(intent) > max_chars:
        return intent, f"the intent has {len(intent)} characters, more than max_intent_chars {max_chars}"
    return intent, None


def clamp_wait(requested: float, default: float, maximum: float) -> tuple[float, str]:
    """Seconds to wait for a request asking `requested`: <= 0 or NaN -> `default`, capped at `maximum`.

    Returns (seconds, note); the note says how the request was changed ('' when it was used as is).
    inf and 1e12 are capped, never passed on to a timer or a condition wait (OverflowError).
    """
    if math.isnan(requested) or requested <= 0:
        return min(float(default), maximum), ""
    if requested > maximum:
        return float(maximum), f" (asked {requested:g} s, capped at {maximum:g} s)"
    return float(requested), ""


def sample_size_limit() -> tuple[int, str]:
    """(bytes, sentence): the largest sample the shared-memory transport of the Fast DDS profile carries.

    Read from FASTRTPS_DEFAULT_PROFILES_FILE (the project's config/fastdds_localhost.xml: 10 MB); (0, '')
    when no profile or no SHM segment size is set. Larger samples are not delivered between processes:
    the subscriber sees them only as lost messages.
    """
    path = os.environ.get("FASTRTPS_DEFAULT_PROFILES_FILE", "")
    try:
        match = re.search(r"<segment_size>\s*(\d+)\s*</segment_size>", open(path).read()) if path else None
    except OSError:
        match = None
    if match is None:
        return 0, ""
    size = int(match.group(1))
    side = int((size / 3) ** 0.5)
    return size, (f"samples larger than the {size / 2**20:.0f} MiB shared-memory segment of {path} are not "
                  f"delivered (rgb8 up to about {side}x{side} px fits; 4000x3000 rgb8 is 34 MiB): they show "
                  f"up as lost messages")


class LostMessages:
    """Counts the messages the middleware lost before a subscription saw them, per topic.

    Causes: a sample too large for the transport, queue overflow, gaps. Each topic's losses are logged
    at most once per `period` seconds.
    """

    def __init__(self, node, period: float):
        self._node, self._period = node, period
        self.counts: dict[str, int] = {}
        self._logged: dict[str, float] = {}

    def callbacks(self, topic: str, hint: str = "") -> SubscriptionEventCallbacks:
        """Event callbacks for create_subscription(..., event_callbacks=...) on `topic`."""
        self.counts[topic] = 0

        def lost(info) -> None:
            self.counts[topic] += int(info.total_count_change)
            now = time.monotonic()
            if now - self._logged.get(topic, -1e9) >= self._period:
                self._logged[topic] = now
                self._node.get_logger().warning(
                    f"{info.total_count_change} message(s) on {topic} lost before delivery "
                    f"({self.counts[topic]} so far){hint}")

        return SubscriptionEventCallbacks(message_lost=lost)

    @property
    def total(self) -> int:
        """Messages lost on all topics so far."""
        return sum(self.counts.values())
