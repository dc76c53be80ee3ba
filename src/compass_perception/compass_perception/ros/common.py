"""Pieces every Compass node shares: parameter specs, `--help`, the spin idiom and a latest-only worker."""

from __future__ import annotations

import argparse
import threading
from collections.abc import Callable, Sequence

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.utilities import remove_ros_args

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
    """Declare every parameter on `node`; returns (values in effect, first error or None).

    A bad override does not raise: the node reports it and stays up instead of dying at start.
    """
    values, error = {}, None
    for name, default in defaults.items():
        description, bound = specs[name]
        try:
            values[name] = node.declare_parameter(name, default, descriptor(description, bound, default)).value
        except Exception as exc:  # noqa: BLE001 - reported by the node
            error = error or f"invalid parameter '{name}': {exc}"
            values[name] = default
    return values, error


def declare_and_validate(node, defaults: dict[str, object], specs: Specs, validate: Callable[[dict], object]):
    """Declare every parameter, then validate; returns (settings or None, first error or None).

    Neither step raises: a node with bad parameters stays up and reports why.
    """
    values, error = declare_all(node, defaults, specs)
    try:
        return validate(values), error
    except ValueError as exc:
        return None, error or f"invalid parameters: {exc}"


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


def spin(node, threads: int = 2) -> None:
    """Spin `node` on a multi-threaded executor until Ctrl-C or shutdown, then clean up (ros2/demos idiom)."""
    executor = MultiThreadedExecutor(num_threads=threads)
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


class LatestWorker:
    """A worker thread that processes only the newest submitted item; older pending items are superseded.

    Subscription callbacks call `submit` (cheap, never blocks on processing); `superseded` counts the
    items that were replaced before the worker got to them.
    """

    def __init__(self, process: Callable[[object], None], name: str):
        self._process = process
        self._cond = threading.Condition()
        self._item: object | None = None
        self._stopping = False
        self.superseded = 0
        self.busy = False
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def submit(self, item: object) -> None:
        """Hand the newest item to the worker, replacing one still waiting."""
        with self._cond:
            if self._item is not None:
                self.superseded += 1
            self._item = item
            self._cond.notify()

    def _run(self) -> None:
        while True:
            with self._cond:
                while self._item is None and not self._stopping:
                    self._cond.wait()
                if self._stopping:
                    return
                item, self._item = self._item, None
                self.busy = True
            try:
                self._process(item)
            finally:
                self.busy = False

    def stop(self, timeout: float = 10.0) -> None:
        """Stop after the item in progress."""
        with self._cond:
            self._stopping = True
            self._cond.notify()
        self._thread.join(timeout)


class BackgroundNode:
    """An rclpy node in a context of its own, spun by a daemon thread (for tools and tests that talk to nodes).

    The spin thread ends with the context; an exception it did not expect is printed and kept in
    `spin_error` instead of vanishing.
    """

    def __init__(self, name: str, domain_id: int | None = None):
        import sys
        import traceback

        from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.spin_error: Exception | None = None

        def run() -> None:
            try:
                while self.context.ok():
                    self.executor.spin_once(timeout_sec=0.05)
            except ExternalShutdownException:
                pass
            except Exception as exc:  # noqa: BLE001 - reported, then the thread ends
                if self.context.ok():
                    traceback.print_exc(file=sys.stderr)
                    self.spin_error = exc

        self._thread = threading.Thread(target=run, name=f"{name}_spin", daemon=True)
        self._thread.start()

    def close(self) -> None:
        """Destroy the node, shut the context down and join the spin thread."""
        try:
            self.node.destroy_node()
        finally:
            rclpy.try_shutdown(context=self.context)
            self._thread.join(timeout=5)
