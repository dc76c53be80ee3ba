"""The pure guards on what reaches the nodes: intent text, service timeouts, depth units."""

import math

import numpy as np
import pytest
from compass_common.ros.guards import check_intent, clamp_wait, printable
from compass_perception.depth.sanity import check_depth_units


def test_printable_escapes_control_and_bidi_characters():
    """Control, bidi and line-separator characters are escaped; ordinary text and accents are kept."""
    shown = printable("café \u202eevil\u202c\x1b[31m\n\u2028end")
    assert shown == "café \\u202eevil\\u202c\\x1b[31m\\n\\u2028end"
    assert all(ch.isprintable() for ch in shown)


def test_printable_cuts_long_text_and_says_how_long():
    """A 100 KB text becomes one short line that states its length."""
    assert printable("x" * 100_000, limit=20) == "x" * 20 + "... (100000 characters)"


@pytest.mark.parametrize("text, reason", [("", "empty"), (" \t\n", "empty"), ("a" * 301, "301 characters")])
def test_check_intent_refuses_empty_and_too_long(text, reason):
    """Empty, whitespace and over-long intents are refused with the reason."""
    assert reason in check_intent(text, 300)[1]


def test_check_intent_strips_and_accepts():
    """A normal intent comes back stripped with no refusal."""
    assert check_intent("  cut paper \n", 300) == ("cut paper", None)


@pytest.mark.parametrize("asked, seconds, capped", [
    (math.inf, 60.0, True), (1e12, 60.0, True), (math.nan, 2.0, False), (-1.0, 2.0, False),
    (0.0, 2.0, False), (5.0, 5.0, False),
])
def test_clamp_wait(asked, seconds, capped):
    """Inf / 1e12 are capped at the maximum (never an OverflowError), NaN / <= 0 mean the default."""
    got, note = clamp_wait(asked, 2.0, 60.0)
    assert got == seconds and bool(note) == capped


def _table(depth_m: float) -> np.ndarray:
    depth = np.full((48, 64), depth_m, np.float32)
    depth[:5] = np.nan
    return depth


@pytest.mark.parametrize("scale, likely", [(1000.0, "millimetres read as metres"),
                                           (0.001, "metres read as millimetres"),
                                           (100.0, "centimetres read as metres")])
def test_depth_in_the_wrong_unit_is_named(scale, likely):
    """A 0.7 m table given in mm, km-ish or cm: not ok, and the message names the likely mistake."""
    verdict = check_depth_units(_table(0.7 * scale))
    assert not verdict.ok and verdict.likely.startswith(likely) and likely in verdict.message
    assert math.isclose(verdict.median_m * verdict.fix_factor, 0.7, rel_tol=1e-5)


def test_plausible_and_empty_depth_pass():
    """Depth in metres passes; a map without a valid pixel is left to the caller's own check."""
    assert check_depth_units(_table(0.7)).ok
    empty = check_depth_units(np.full((4, 4), np.nan, np.float32))
    assert empty.ok and math.isnan(empty.median_m)


def test_depth_range_is_validated():
    """Low must be below high."""
    with pytest.raises(ValueError, match="low < high"):
        check_depth_units(_table(0.7), (2.0, 1.0))
