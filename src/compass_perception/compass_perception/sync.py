"""Approximate-time matching of several message streams by stamp (ROS-free; message_filters is not here).

One stream is the pivot (the colour image). A match is the newest pivot message for which every other
stream holds a message within ``slop`` seconds; each other stream contributes its nearest message.
On a match, that pivot message and every older one leave the queue (older ones are counted as
dropped: the consumer only wants the latest frame), and the other streams drop what is not newer than
the matched stamps.
"""

from __future__ import annotations

import bisect
import threading
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any


@dataclass
class Match:
    """Messages of one matched set, keyed by stream name, and the pivot's stamp in nanoseconds."""

    stamp_ns: int
    messages: dict[str, Any]


class ApproximateTimeSync:
    """Thread-safe matcher; call add() from any subscription callback."""

    def __init__(self, streams: Sequence[str], slop: float, queue_size: int = 10) -> None:
        streams = list(streams)
        if not streams or len(set(streams)) != len(streams):
            raise ValueError(f"streams must be distinct names, got {streams}")
        if not slop >= 0:
            raise ValueError(f"slop must be >= 0 seconds, got {slop}")
        if queue_size < 1:
            raise ValueError(f"queue_size must be >= 1, got {queue_size}")
        self.pivot = streams[0]
        self.streams = streams
        self.slop_ns = int(round(slop * 1e9))
        self.queue_size = queue_size
        self._queues: dict[str, list[tuple[int, int, Any]]] = {s: [] for s in streams}
        self._seq = 0
        self._lock = threading.Lock()
        self.dropped = 0  # pivot messages that left the queue without being part of a match

    def add(self, stream: str, stamp_ns: int, msg: Any) -> Match | None:
        """Queue msg of stream at stamp_ns; return the newest complete match, if there now is one."""
        if stream not in self._queues:
            raise ValueError(f"unknown stream '{stream}'; known: {self.streams}")
        with self._lock:
            queue = self._queues[stream]
            self._seq += 1
            bisect.insort(queue, (int(stamp_ns), self._seq, msg), key=lambda item: item[:2])
            while len(queue) > self.queue_size:
                queue.pop(0)
                if stream == self.pivot:
                    self.dropped += 1
            return self._match()

    def _nearest(self, stream: str, stamp_ns: int) -> int | None:
        """Index of the message of stream nearest to stamp_ns within slop, else None."""
        queue = self._queues[stream]
        best, best_dt = None, None
        for i, (stamp, _, _) in enumerate(queue):
            dt = abs(stamp - stamp_ns)
            if dt <= self.slop_ns and (best_dt is None or dt < best_dt):
                best, best_dt = i, dt
        return best

    def _match(self) -> Match | None:
        pivots = self._queues[self.pivot]
        for p in range(len(pivots) - 1, -1, -1):
            stamp = pivots[p][0]
            picks = {s: self._nearest(s, stamp) for s in self.streams[1:]}
            if any(i is None for i in picks.values()):
                continue
            messages = {self.pivot: pivots[p][2]}
            for s, i in picks.items():
                queue = self._queues[s]
                used = queue[i][0]
                messages[s] = queue[i][2]
                self._queues[s] = [item for item in queue if item[0] > max(used, stamp)]
            self.dropped += p
            del pivots[: p + 1]
            return Match(stamp, messages)
        return None

    def pending(self) -> dict[str, int]:
        """Queue lengths per stream (for diagnostics)."""
        with self._lock:
            return {s: len(q) for s, q in self._queues.items()}
