"""The approximate-time synchroniser: matching within slop, latest-only, drop counting, validation."""

from __future__ import annotations

import threading

import pytest
from compass_perception.sync import ApproximateTimeSync

MS = 1_000_000


def test_exact_stamps_match_when_the_last_stream_arrives():
    """A match is emitted only once every stream has a message for the frame."""
    sync = ApproximateTimeSync(["color", "info", "depth"], slop=0.01)
    assert sync.add("color", 100 * MS, "c1") is None
    assert sync.add("info", 100 * MS, "i1") is None
    match = sync.add("depth", 100 * MS, "d1")
    assert match is not None and match.stamp_ns == 100 * MS
    assert match.messages == {"color": "c1", "info": "i1", "depth": "d1"}
    assert sync.pending() == {"color": 0, "info": 0, "depth": 0} and sync.dropped == 0


def test_slop_bounds_the_stamp_difference():
    """Depth 8 ms off matches with slop 10 ms; 12 ms off does not."""
    sync = ApproximateTimeSync(["color", "depth"], slop=0.010)
    sync.add("color", 0, "c")
    assert sync.add("depth", 12 * MS, "far") is None
    assert sync.add("depth", -8 * MS, "near").messages["depth"] == "near"


def test_nearest_partner_is_chosen():
    """Of several depth images within slop, the one nearest the colour stamp is used."""
    sync = ApproximateTimeSync(["color", "depth"], slop=0.05)
    sync.add("depth", 0, "d0")
    sync.add("depth", 30 * MS, "d30")
    assert sync.add("color", 25 * MS, "c").messages["depth"] == "d30"


def test_only_the_latest_frame_is_emitted_and_older_ones_count_as_dropped():
    """When colour frames pile up, the newest matched one wins; the older ones are dropped."""
    sync = ApproximateTimeSync(["color", "info"], slop=0.001)
    for k in range(3):
        assert sync.add("color", k * 33 * MS, f"c{k}") is None
    match = sync.add("info", 66 * MS, "i2")
    assert match.messages["color"] == "c2"
    assert sync.dropped == 2
    # An info that arrives late for an already-dropped frame matches nothing.
    assert sync.add("info", 33 * MS, "i1") is None


def test_queue_size_bounds_memory_and_counts_overflow():
    """A pivot stream that never matches keeps at most queue_size messages; overflow is counted."""
    sync = ApproximateTimeSync(["color", "depth"], slop=0.0, queue_size=3)
    for k in range(10):
        sync.add("color", k, "c")
    assert sync.pending()["color"] == 3 and sync.dropped == 7


def test_out_of_order_arrivals():
    """Messages arriving out of stamp order still pair with their true partners."""
    sync = ApproximateTimeSync(["color", "depth"], slop=0.002)
    sync.add("color", 40 * MS, "c40")
    sync.add("color", 20 * MS, "c20")
    match = sync.add("depth", 20 * MS, "d20")
    assert match.messages == {"color": "c20", "depth": "d20"}
    assert sync.add("depth", 41 * MS, "d41").messages == {"color": "c40", "depth": "d41"}


def test_single_stream_matches_immediately():
    """With only the colour stream (no depth, no info) every message is its own match."""
    sync = ApproximateTimeSync(["color"], slop=0.0)
    assert sync.add("color", 5, "c").messages == {"color": "c"}


def test_concurrent_adds_are_safe():
    """Two threads feeding streams lose no frames: every colour frame is matched or dropped."""
    sync = ApproximateTimeSync(["color", "info"], slop=0.0, queue_size=1000)
    matches = []

    def feed(stream):
        for k in range(500):
            m = sync.add(stream, k, k)
            if m is not None:
                matches.append(m)

    threads = [threading.Thread(target=feed, args=(s,)) for s in ("color", "info")]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(matches) + sync.dropped == 500
    assert all(m.messages["color"] == m.messages["info"] for m in matches)


@pytest.mark.parametrize("kwargs, match", [
    ({"streams": [], "slop": 0.1}, "distinct"), ({"streams": ["a", "a"], "slop": 0.1}, "distinct"),
    ({"streams": ["a"], "slop": -1.0}, "slop"), ({"streams": ["a"], "slop": 0.1, "queue_size": 0}, "queue_size"),
])
def test_validation(kwargs, match):
    """Bad construction arguments raise ValueError naming the argument."""
    with pytest.raises(ValueError, match=match):
        ApproximateTimeSync(**kwargs)


def test_unknown_stream():
    """Adding to a stream that was not declared is an error."""
    with pytest.raises(ValueError, match="unknown stream"):
        ApproximateTimeSync(["color"], 0.1).add("depth", 0, None)
