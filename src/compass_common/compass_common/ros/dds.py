"""Loopback-only DDS for every Compass process that starts rclpy: `init_rclpy` in place of `rclpy.init`.

rmw_fastrtps (Jazzy, 8.4) implements ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST by appending a shared-memory
and a UDPv4 transport of its own to those of the Fast DDS XML profile. That UDPv4 transport has no interface
whitelist, and Fast DDS (2.14) opens the send sockets of such a transport on 0.0.0.0 and on every other
interface; no profile setting reaches it. So when LOCALHOST is asked for and no Fast DDS profile of the
user's own is in force, `init_rclpy` loads the project's profile (config/fastdds_localhost.xml: discovery
unicast to 127.0.0.1, UDP on 127.0.0.1 only, a 10 MiB shared-memory segment), which itself keeps discovery
on this machine, and starts rclpy with the range SYSTEM_DEFAULT, under which rmw_fastrtps leaves the
transports to the profile: every socket is then bound on 127.0.0.1.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Mapping
from pathlib import Path

PROFILE_VAR = "FASTRTPS_DEFAULT_PROFILES_FILE"
RANGE_VAR = "ROS_AUTOMATIC_DISCOVERY_RANGE"
PROFILE_NAME = "fastdds_localhost.xml"
#: Fast DDS loads this file from the working directory when PROFILE_VAR is unset: a profile of the user's.
CWD_PROFILE = "DEFAULT_FASTRTPS_PROFILES.xml"
UNCONFINED = "rmw_fastrtps's LOCALHOST mode binds UDP send sockets on 0.0.0.0 and on every interface"


def project_profile() -> Path | None:
    """The project's loopback profile: the source tree's config/ (editable installs) or compass_bringup's share."""
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p] + [sys.prefix]
    candidates = [Path(__file__).resolve().parents[4] / "config" / PROFILE_NAME]
    candidates += [Path(p) / "share" / "compass_bringup" / "config" / PROFILE_NAME for p in prefixes]
    return next((path for path in candidates if path.is_file()), None)


def loopback_plan(env: Mapping[str, str], profile: Path | None, cwd: Path) -> tuple[dict[str, str | None], str]:
    """(environment changes for rclpy.init, sentence for the log) that make LOCALHOST mean loopback only.

    Nothing changes unless rmw_fastrtps runs with LOCALHOST asked for (ROS_AUTOMATIC_DISCOVERY_RANGE, or the
    deprecated ROS_LOCALHOST_ONLY=1 that rcl maps to it). A Fast DDS profile of the user's own (PROFILE_VAR
    naming another file, or CWD_PROFILE in the working directory) and ROS_STATIC_PEERS (peers that may be on
    other machines) are never overridden: the sentence then says what is bound. None in the changes: unset.
    """
    rmw = env.get("RMW_IMPLEMENTATION") or "rmw_fastrtps_cpp"
    localhost = env.get(RANGE_VAR) == "LOCALHOST" or env.get("ROS_LOCALHOST_ONLY") == "1"
    if not localhost or not rmw.startswith("rmw_fastrtps"):
        return {}, ""
    given = env.get(PROFILE_VAR, "")
    if given and (profile is None or Path(given).resolve() != profile.resolve()):
        return {}, f"Fast DDS profile {given} is used as given, so {UNCONFINED}"
    if not given and (cwd / CWD_PROFILE).is_file():
        return {}, f"Fast DDS profile {cwd / CWD_PROFILE} is used as found, so {UNCONFINED}"
    if env.get("ROS_STATIC_PEERS", "").strip():
        return {}, f"ROS_STATIC_PEERS is set, so {UNCONFINED} to reach those peers"
    if profile is None:
        return {}, f"the project's Fast DDS profile {PROFILE_NAME} is not installed, so {UNCONFINED}"
    return ({PROFILE_VAR: str(profile), RANGE_VAR: "SYSTEM_DEFAULT", "ROS_LOCALHOST_ONLY": None},
            f"loopback only: Fast DDS profile {profile} (discovery and UDP on 127.0.0.1, shared memory); rmw "
            f"gets the discovery range SYSTEM_DEFAULT in place of LOCALHOST, whose UDP transport binds every interface")


def _update(changes: Mapping[str, str | None]) -> None:
    for key, value in changes.items():
        if value is None:
            os.environ.pop(key, None)
        else:
            os.environ[key] = value


def init_rclpy(**kwargs) -> None:
    """`rclpy.init(**kwargs)` under `loopback_plan`; its sentence is logged (a warning when not loopback only).

    The profile stays in the environment: Fast DDS reads it when the process makes its first participant,
    after init, and child processes inherit it. The discovery range is restored once rcl has read it.
    """
    import rclpy
    from rclpy.logging import get_logger

    changes, note = loopback_plan(os.environ, project_profile(), Path.cwd())
    restore = {key: os.environ.get(key) for key in changes if key != PROFILE_VAR}
    _update(changes)
    try:
        rclpy.init(**kwargs)
    finally:
        _update(restore)
    if note:
        logger = get_logger("compass_dds")
        (logger.info if changes else logger.warning)(note)
