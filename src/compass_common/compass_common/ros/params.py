"""Node parameters: one spec per parameter (description + range or choices), declared, validated, listed by --help.

A node declares every parameter read-only with its description and bound, refuses names it never
declared (a misspelled key in a parameter file) and validates the values in one pure function; any
problem raises ParameterError, which ends the process with EXIT_BAD_PARAMETERS.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.utilities import remove_ros_args

#: Exit status of a node or the stack that refused its parameters.
EXIT_BAD_PARAMETERS = 2


class ParameterError(ValueError):
    """The parameters of a node are unknown or invalid: the node must not start."""

# A parameter spec: name -> (description, bound); bound is (low, high) for numbers, a tuple of allowed
# strings, or None (any value of the default's type).
Specs = dict[str, tuple[str, object]]


def _is_choice(bound: object) -> bool:
    return isinstance(bound, tuple) and bool(bound) and isinstance(bound[0], str)


def descriptor(description: str, bound: object, default: object, read_only: bool = True) -> ParameterDescriptor:
    """ParameterDescriptor with the description and the range or choices of `bound`."""
    out = ParameterDescriptor(description=description, read_only=read_only)
    if _is_choice(bound):
        out.additional_constraints = "one of: " + ", ".join(bound)
    elif isinstance(bound, tuple) and isinstance(default, list):
        out.additional_constraints = f"every element in [{bound[0]}, {bound[1]}]"
    elif isinstance(bound, tuple) and isinstance(default, int) and not isinstance(default, bool):
        out.integer_range = [IntegerRange(from_value=int(bound[0]), to_value=int(bound[1]), step=1)]
    elif isinstance(bound, tuple):
        out.floating_point_range = [FloatingPointRange(from_value=float(bound[0]), to_value=float(bound[1]),
                                                       step=0.0)]
    return out


def check_values(values: dict[str, object], specs: Specs, defaults: dict[str, object] | None = None) -> None:
    """Raise ValueError naming the first parameter that is unknown, out of range or not an allowed choice.

    A numeric range applies to every element of a list value; with `defaults`, a parameter whose default
    is a list must be given a list.
    """
    for name, value in values.items():
        if name not in specs:
            raise ValueError(f"unknown parameter '{name}'")
        if defaults is not None and isinstance(defaults.get(name), list) and not isinstance(value, list | tuple):
            raise ValueError(f"parameter '{name}' must be a list, got {value!r}")
        bound = specs[name][1]
        if _is_choice(bound):
            if value not in bound:
                raise ValueError(f"parameter '{name}' must be one of {list(bound)}, got {value!r}")
        elif isinstance(bound, tuple):
            for item in value if isinstance(value, list | tuple) else [value]:
                if isinstance(item, bool) or not isinstance(item, int | float) or not bound[0] <= item <= bound[1]:
                    raise ValueError(f"parameter '{name}' must be a number in [{bound[0]}, {bound[1]}], "
                                     f"got {value!r}")


def declare_all(node, defaults: dict[str, object], specs: Specs) -> tuple[dict[str, object], str | None]:
    """Declare every parameter on `node`; returns (values in effect, first error or None)."""
    values, error = {}, None
    for name, default in defaults.items():
        description, bound = specs[name]
        try:
            values[name] = node.declare_parameter(name, default, descriptor(description, bound, default)).value
        except Exception as exc:  # noqa: BLE001 - reported by the node
            error = error or f"invalid parameter '{name}': {exc}"
            values[name] = default
    return values, error


def unknown_overrides(node) -> list[str]:
    """Names given to `node` (parameter file, -p) that it never declared: misspelled keys such as 'segmentr'."""
    overrides = getattr(node, "_parameter_overrides", {})  # rclpy keeps the node's overrides here (Jazzy)
    return sorted(name for name in overrides if not node.has_parameter(name))


def declare_and_validate(node, defaults: dict[str, object], specs: Specs, validate: Callable[[dict], object]):
    """Declare every parameter, refuse unknown names, then validate; returns (settings, None).

    Raises ParameterError (after logging it as FATAL) on an unknown name, a value of the wrong type, out of
    range or inconsistent: a node must not run half-configured. `spin` turns it into exit status 2.
    """
    values, error = declare_all(node, defaults, specs)
    unknown = unknown_overrides(node)
    if error is None and unknown:
        error = (f"unknown parameter(s) {', '.join(repr(u) for u in unknown)} for {node.get_name()} "
                 f"(run it with --help for the list)")
    if error is None:
        try:
            return validate(values), None
        except ValueError as exc:
            error = f"invalid parameters: {exc}"
    node.get_logger().fatal(f"{error}; not starting")
    raise ParameterError(error)


def parse_cli(argv: Sequence[str], prog: str, summary: str, defaults: dict[str, object], specs: Specs,
              params_file: str) -> None:
    """Handle `--help` (listing every parameter with its default) and refuse unknown non-ROS arguments."""
    parser = argparse.ArgumentParser(
        prog=prog,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description=f"{summary}\nSet parameters with --ros-args -p name:=value or --ros-args --params-file "
                    f"{params_file}.",
        epilog="parameters (default):\n" + "\n".join(
            f"  {name} ({defaults[name]!r}): {specs[name][0]}" for name in defaults),
    )
    parser.parse_args(remove_ros_args(list(argv))[1:])
