"""Pieces every Compass node shares: parameter specs, `--help`, the spin idiom, a latest-only worker, guards.

The guards are for what comes in from the ROS graph: intent text, service timeouts, lost messages.
"""

from __future__ import annotations

import argparse
import math
import sys
import threading
import time
import unicodedata
from collections.abc import Callable, Sequence

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.utilities import remove_ros_args

#: Exit status of a node or the stack that refused its parameters.
EXIT_BAD_PARAMETERS = 2
#: How long shutdown waits for a worker's item in progress before leaving it (daemon thread) behind.
WORKER_STOP_TIMEOUT_S = 1.0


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


def spin(make_node: Callable[[], object], threads: int = 2) -> None:
    """Build the node and spin it on a multi-threaded executor until SIGINT / SIGTERM (ros2/demos idiom).

    rclpy's signal handlers shut the context down on SIGINT and SIGTERM, which ends `spin`; nothing the
    node does may hold an executor thread for long (service waits are asynchronous), the workers are
    left after WORKER_STOP_TIMEOUT_S and `exit_now` skips the module teardown, so the process ends
    within about a second in every state.
    Parameters the node refuses end the process with EXIT_BAD_PARAMETERS.
    """
    try:
        node = make_node()
    except ParameterError:
        rclpy.try_shutdown()
        sys.exit(EXIT_BAD_PARAMETERS)
    executor = MultiThreadedExecutor(num_threads=threads)
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    exit_now(0)


def exit_now(code: int) -> None:
    """End the process at once after a clean ROS shutdown, skipping the interpreter's module teardown.

    Tearing down torch, transformers and open3d took 3.4 s after compassnet_node had shut down (measured
    on the 2-core machine), past the 2 s a SIGTERM may take; nothing is left to write but stdio.
    """
    import os

    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


# --------------------------------------------------------------------------- input guards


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
    import os
    import re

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

    def stop(self, timeout: float = WORKER_STOP_TIMEOUT_S) -> None:
        """Stop after the item in progress, waiting for it at most `timeout` s (the thread is a daemon)."""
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
