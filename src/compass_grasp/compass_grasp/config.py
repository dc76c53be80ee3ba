"""GraspConfig <-> flat "group.name" settings, the form ROS parameters and YAML files use (one source of defaults).

Flat names: the GraspConfig fields themselves (backend, min_affordance, ...), and `gripper.*`,
`antipodal.*`, `anygrasp.*` for the nested dataclasses. Tuples become lists; an unknown support plane
(None) is written as [0, 0, 0, 0], because a ROS parameter cannot hold "none".
"""

from __future__ import annotations

from dataclasses import fields, is_dataclass, replace

from compass_grasp.antipodal import AntipodalConfig
from compass_grasp.anygrasp_backend import AnyGraspConfig
from compass_grasp.gripper import GripperConfig
from compass_grasp.planner import GraspConfig

GROUPS = {"gripper": GripperConfig, "antipodal": AntipodalConfig, "anygrasp": AnyGraspConfig}
NO_PLANE = [0.0, 0.0, 0.0, 0.0]


def _plain(value):
    if isinstance(value, tuple):
        return [float(v) if isinstance(v, float | int) and not isinstance(v, bool) else v for v in value]
    return value


def config_to_flat(config: GraspConfig | None = None) -> dict[str, object]:
    """Flat settings of `config` (GraspConfig() when None), in declaration order."""
    config = config or GraspConfig()
    out: dict[str, object] = {}
    for f in fields(config):
        value = getattr(config, f.name)
        if is_dataclass(value):
            for sub in fields(value):
                out[f"{f.name}.{sub.name}"] = _plain(getattr(value, sub.name))
        elif f.name == "support_plane":
            out[f.name] = list(NO_PLANE) if value is None else [float(v) for v in value]
        else:
            out[f.name] = _plain(value)
    return out


def config_from_flat(values: dict[str, object]) -> GraspConfig:
    """GraspConfig from flat settings (missing names keep their defaults); ValueError names a bad one."""
    top: dict[str, object] = {}
    groups: dict[str, dict[str, object]] = {name: {} for name in GROUPS}
    known = config_to_flat()
    for name, value in values.items():
        if name not in known:
            raise ValueError(f"unknown grasp setting '{name}'")
        group, _, sub = name.partition(".")
        if sub:
            groups[group][sub] = tuple(value) if isinstance(value, list) else value
        elif name == "support_plane":
            plane = [float(v) for v in value]
            if len(plane) != 4:
                raise ValueError(f"support_plane must have 4 numbers (a, b, c, d), got {plane}")
            top[name] = None if all(v == 0 for v in plane) else tuple(plane)
        else:
            top[name] = value
    base = GraspConfig()
    nested = {name: replace(getattr(base, name), **groups[name]) for name in GROUPS if groups[name]}
    return replace(base, **top, **nested)
