"""loopback_plan: when a Compass process loads the project's Fast DDS profile, and what it never overrides."""

from __future__ import annotations

from pathlib import Path

import pytest
from compass_common.ros.dds import PROFILE_VAR, RANGE_VAR, loopback_plan, project_profile

APPLIED = {RANGE_VAR: "SYSTEM_DEFAULT", "ROS_LOCALHOST_ONLY": None}


@pytest.fixture
def profile(tmp_path: Path) -> Path:
    path = tmp_path / "share" / "fastdds_localhost.xml"
    path.parent.mkdir()
    path.write_text("<profiles/>")
    return path


def test_the_shipped_profile_is_found():
    """The source tree's config/fastdds_localhost.xml, a loopback-only profile without multicast."""
    path = project_profile()
    assert path is not None and path.name == "fastdds_localhost.xml"
    text = path.read_text()
    assert "<useBuiltinTransports>false</useBuiltinTransports>" in text
    assert "<address>127.0.0.1</address>" in text and "Multicast" not in text


@pytest.mark.parametrize("env", [
    {RANGE_VAR: "LOCALHOST"},
    {"ROS_LOCALHOST_ONLY": "1"},
    {RANGE_VAR: "LOCALHOST", "ROS_LOCALHOST_ONLY": "1", "RMW_IMPLEMENTATION": "rmw_fastrtps_cpp"},
])
def test_localhost_without_a_profile_gets_the_project_profile(env, profile, tmp_path):
    """LOCALHOST asked for, no profile: the project's profile and SYSTEM_DEFAULT for rmw, said in the log."""
    changes, note = loopback_plan(env, profile, tmp_path)
    assert changes == {PROFILE_VAR: str(profile), **APPLIED}
    assert note.startswith("loopback only: Fast DDS profile") and str(profile) in note


def test_the_project_profile_given_explicitly_is_applied_the_same_way(profile, tmp_path):
    """The Makefile and the test harness export the project's own profile: not a profile of the user's."""
    changes, _ = loopback_plan({RANGE_VAR: "LOCALHOST", PROFILE_VAR: str(profile)}, profile, tmp_path)
    assert changes == {PROFILE_VAR: str(profile), **APPLIED}


@pytest.mark.parametrize("extra, said", [
    ({PROFILE_VAR: "/etc/my_fastdds.xml"}, "/etc/my_fastdds.xml is used as given"),
    ({"ROS_STATIC_PEERS": "192.168.1.7"}, "ROS_STATIC_PEERS is set"),
])
def test_a_users_own_profile_or_static_peers_are_never_overridden(extra, said, profile, tmp_path):
    """Nothing changes; the sentence says that rmw_fastrtps then binds outside loopback."""
    changes, note = loopback_plan({RANGE_VAR: "LOCALHOST", **extra}, profile, tmp_path)
    assert changes == {}
    assert said in note and "0.0.0.0" in note


def test_a_default_profile_in_the_working_directory_is_the_users(profile, tmp_path):
    """Fast DDS loads DEFAULT_FASTRTPS_PROFILES.xml from the working directory when no file is named."""
    (tmp_path / "DEFAULT_FASTRTPS_PROFILES.xml").write_text("<profiles/>")
    changes, note = loopback_plan({RANGE_VAR: "LOCALHOST"}, profile, tmp_path)
    assert changes == {} and "DEFAULT_FASTRTPS_PROFILES.xml is used as found" in note


@pytest.mark.parametrize("env", [
    {},
    {RANGE_VAR: "SYSTEM_DEFAULT"},
    {RANGE_VAR: "SUBNET"},
    {RANGE_VAR: "OFF"},
    {RANGE_VAR: "LOCALHOST", "RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"},
])
def test_other_ranges_and_other_rmws_are_left_alone(env, profile, tmp_path):
    """Only rmw_fastrtps's LOCALHOST needs the profile; nothing is changed or logged otherwise."""
    assert loopback_plan(env, profile, tmp_path) == ({}, "")


def test_a_missing_project_profile_is_said(tmp_path):
    """Installed without config/: nothing applied, and the log says what rmw_fastrtps binds instead."""
    changes, note = loopback_plan({RANGE_VAR: "LOCALHOST"}, None, tmp_path)
    assert changes == {} and "not installed" in note
