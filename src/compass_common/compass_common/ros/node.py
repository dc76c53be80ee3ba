"""The base of every Compass node: a lifecycle node with parameters, a status line, a latest-only worker, main().

States (rclpy.lifecycle, the ROS 2 managed-node state machine; services ~/change_state, ~/get_state):
- unconfigured: parameters are declared and validated (refused ones end the process with status 2);
  the status timer runs; nothing is subscribed or published.
- configure: the node loads its models, creates its publishers, subscriptions and worker thread. When
  loading fails the transition fails: the node stays unconfigured and up, and says why every status
  period (a missing checkpoint never turns into a restart loop).
- inactive: inputs arrive and are counted and logged, never processed; nothing is published.
- active: inputs are processed and results published.
- deactivate stops publishing (results finished meanwhile are withheld and counted); cleanup stops the
  worker, destroys publishers and subscriptions and frees the models; shutdown does the same from any
  state and leaves the node finalized.
A plain start (`ros2 run`, the console scripts, compass-stack) configures and activates at once; with the
parameter `autostart` false the node waits unconfigured for a lifecycle manager.
"""

from __future__ import annotations

import gc
import sys
import threading
import time
import traceback
from collections.abc import Callable, Sequence

import rclpy
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn

from compass_common.ros.dds import init_rclpy
from compass_common.ros.guards import LostMessages
from compass_common.ros.params import (
    EXIT_BAD_PARAMETERS,
    ParameterError,
    Specs,
    declare_and_validate,
    descriptor,
    parse_cli,
)

#: How long shutdown waits for a worker's item in progress before leaving it (daemon thread) behind.
WORKER_STOP_TIMEOUT_S = 1.0
#: The parameter every node has besides its own: (default, description).
AUTOSTART = (True, "configure and activate at start; false: wait unconfigured for a lifecycle manager "
                   "(~/change_state)")


class ConfigureError(RuntimeError):
    """The node cannot be configured (models or backend missing); the message says why and what to set."""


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


class CompassNode(LifecycleNode):
    """Lifecycle base of perception_node, compassnet_node and grasp_node.

    A subclass sets NAME and NOT_RUNNING (the start of the line repeated while it cannot run) and
    implements `load` (models; raise ConfigureError), `create_interfaces` (publishers with
    `self.publisher`, subscriptions with `self.subscription`), `process` (the worker's item), `release`
    (drop the models), `status_line` and `ready_line`. Settings are validated in __init__ and
    kept in `self.settings`; they need `status_period`.
    """

    NAME = "compass_node"
    NOT_RUNNING = "the node is not running"

    def __init__(self, defaults: dict[str, object], specs: Specs, validate: Callable[[dict], object]) -> None:
        super().__init__(self.NAME)
        default, description = AUTOSTART
        try:
            self.autostart = bool(self.declare_parameter(
                "autostart", default, descriptor(description, None, default)).value)
        except Exception as exc:  # noqa: BLE001 - a value of the wrong type: reported like every other
            self.get_logger().fatal(f"invalid parameter 'autostart': {exc}; not starting")
            raise ParameterError(f"invalid parameter 'autostart': {exc}") from exc
        self.settings, _ = declare_and_validate(self, defaults, specs, validate)
        self.error: str | None = None  # why the last configure failed
        self.worker: LatestWorker | None = None
        self.ignored = self.withheld = 0  # inputs that came while not active; results finished while not
        self._active = False
        self._entities: list = []  # publishers and subscriptions of the configured node
        self._last_status: str | None = None
        self._last_logged: dict[str, float] = {}
        self.lost = LostMessages(self, self.settings.status_period)  # event callbacks for the subscriptions
        self.create_timer(self.settings.status_period, self._status, callback_group=MutuallyExclusiveCallbackGroup())

    # ------------------------------------------------------------------ what a node implements

    def load(self) -> None:
        """Load models / backends (raise ConfigureError saying what to set)."""

    def create_interfaces(self) -> None:
        """Create publishers and subscriptions (with `publisher` / `subscription`)."""

    def process(self, item: object) -> None:
        """Work on one item the worker took (runs on the worker thread)."""

    def release(self) -> None:
        """Drop the references to the models so that their memory can be freed."""

    def status_line(self) -> str:
        """The counts of the status line."""
        return ""

    def ready_line(self) -> str:
        """What the node is set up to do, logged when it becomes active."""
        return ""

    # ------------------------------------------------------------------ helpers for subclasses

    @property
    def active(self) -> bool:
        """True while the node is in the active state."""
        return self._active

    @property
    def superseded(self) -> int:
        """Items the worker dropped because a newer one came first (since the last configure)."""
        return self.worker.superseded if self.worker is not None else 0

    @property
    def state_label(self) -> str:
        """The current lifecycle state ('unconfigured', 'inactive', 'active', 'finalized', or a transition)."""
        return self._state_machine.current_state[1]

    def publisher(self, msg_type, topic: str, qos):
        """A lifecycle publisher: publishes only while the node is active; destroyed on cleanup."""
        pub = self.create_lifecycle_publisher(msg_type, topic, qos)
        self._entities.append(pub)
        return pub

    def subscription(self, msg_type, topic: str, callback, qos, **kwargs):
        """A subscription that lives from configure to cleanup."""
        sub = self.create_subscription(msg_type, topic, callback, qos, **kwargs)
        self._entities.append(sub)
        return sub

    def accepting(self, what: str) -> bool:
        """True when active; otherwise `what` (an input) is counted as ignored and logged once per period."""
        if self._active:
            return True
        self.ignored += 1
        self.log_once_per_period("ignored", f"{what} ignored: {self.NAME} is {self.state_label}, not active "
                                            f"({self.ignored} inputs ignored so far)")
        return False

    def may_publish(self, what: str) -> bool:
        """True when active; otherwise a result finished after deactivation is counted as withheld."""
        if self._active:
            return True
        self.withheld += 1
        self.log_once_per_period("withheld", f"{what} not published: {self.NAME} is {self.state_label}")
        return False

    def log_once_per_period(self, key: str, text: str, error: bool = False) -> None:
        """Log `text` unless the same key was logged within status_period (bad inputs repeat at 30 Hz)."""
        now = time.monotonic()
        if now - self._last_logged.get(key, -1e9) >= self.settings.status_period:
            self._last_logged[key] = now
            (self.get_logger().error if error else self.get_logger().warning)(text)

    # ------------------------------------------------------------------ lifecycle transitions

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Load the models, create publishers, subscriptions and the worker; FAILURE when loading fails."""
        try:
            self.load()
        except ConfigureError as exc:
            self.error = str(exc)
        except Exception as exc:  # noqa: BLE001 - reported, the node stays unconfigured
            self.error = f"{type(exc).__name__}: {exc}\n{traceback.format_exc()}"
        if self.error is not None:
            self.get_logger().error(f"{self.NAME} NOT READY: {self.error}; the node stays up, unconfigured")
            self._teardown()
            return TransitionCallbackReturn.FAILURE
        self.create_interfaces()
        self.worker = LatestWorker(self.process, f"{self.NAME}_worker")
        self.get_logger().info(f"{self.NAME} configured")
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Enable the publishers, then accept inputs."""
        result = super().on_activate(state)
        self._active = result == TransitionCallbackReturn.SUCCESS
        self.get_logger().info(f"{self.NAME} ready: {self.ready_line()}")
        return result

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Stop accepting inputs, then disable the publishers."""
        self._active = False
        self.get_logger().info(f"{self.NAME} deactivated: inputs are counted, not processed")
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Stop the worker, destroy publishers and subscriptions, free the models."""
        self._teardown()
        self.get_logger().info(f"{self.NAME} cleaned up: models freed")
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Release everything from any state; the node is finalized."""
        self._active = False
        self._teardown()
        self.get_logger().info(f"{self.NAME} shut down (finalized)")
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        """A transition raised: release everything and go back to unconfigured."""
        self._active = False
        self._teardown()
        return TransitionCallbackReturn.SUCCESS

    def start(self) -> None:
        """Configure and activate when `autostart` is set (a plain start goes straight to active)."""
        if not self.autostart:
            self.get_logger().info(f"{self.NAME} unconfigured, waiting for a lifecycle manager (autostart false)")
            return
        if self.trigger_configure() == TransitionCallbackReturn.SUCCESS:
            self.trigger_activate()

    def stop_worker(self, timeout: float = WORKER_STOP_TIMEOUT_S) -> None:
        """Stop the worker thread after its item in progress (waiting at most `timeout` s)."""
        if self.worker is not None:
            self.worker.stop(timeout)

    def _teardown(self) -> None:
        self.stop_worker()
        self.worker = None
        for entity in reversed(self._entities):
            if hasattr(entity, "publish"):
                self.destroy_lifecycle_publisher(entity)
            else:
                self.destroy_subscription(entity)
        self._entities.clear()
        self.release()
        gc.collect()
        _empty_device_cache()

    def _status(self) -> None:
        if self.error is not None and not self._entities:
            self.get_logger().error(f"{self.NOT_RUNNING}: {self.error}")
        text = self.status_line()
        if self.ignored or self.withheld:
            text += f"; while not active: {self.ignored} inputs ignored, {self.withheld} results withheld"
        text = f"[{self.state_label}] {text}"
        if text != self._last_status:
            self._last_status = text
            self.get_logger().info(text)

    def destroy_node(self) -> None:
        """Stop the worker, then the node."""
        self._active = False
        self.stop_worker()
        super().destroy_node()


def _empty_device_cache() -> None:
    """Return freed CUDA memory to the device when torch is loaded and a GPU is in use."""
    torch = sys.modules.get("torch")
    if torch is not None and torch.cuda.is_available():
        torch.cuda.empty_cache()


def node_main(node_class: type[CompassNode], argv: Sequence[str] | None, summary: str, defaults: dict[str, object],
              specs: Specs, params_file: str, threads: int = 2) -> None:
    """main() of a node: --help, rclpy.init, build, autostart, spin until SIGINT / SIGTERM, clean exit."""
    argv = list(sys.argv if argv is None else argv)
    default, description = AUTOSTART
    parse_cli(argv, node_class.NAME, summary, {**defaults, "autostart": default},
              {**specs, "autostart": (description, None)}, params_file)
    init_rclpy(args=argv)
    spin(node_class, threads)


def spin(make_node: Callable[[], CompassNode], threads: int = 2) -> None:
    """Build the node, autostart it and spin it on a multi-threaded executor until SIGINT / SIGTERM.

    The ros2/demos idiom: rclpy's signal handlers shut the context down on SIGINT and SIGTERM, which ends
    `spin`; nothing the node does may hold an executor thread for long (service waits are asynchronous),
    the workers are left after WORKER_STOP_TIMEOUT_S and `exit_now` skips the module teardown, so the
    process ends within about a second in every state.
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
        node.start()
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
        init_rclpy(context=self.context, domain_id=domain_id)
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
