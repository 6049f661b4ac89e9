"""The ``main()`` shared by the uav-search nodes: init, build, spin, shut down.

- A bad parameter (ValueError or a ROS parameter exception while building the
  node) exits with code 2 and one clear line on stderr.
- SIGINT or SIGTERM, once or many times, even during start-up: the node stops
  spinning, calls its ``interrupted()`` (the world writes what it has, marked
  "interrupted"), shuts down quietly and exits 0. Further signals during the
  shutdown are ignored, so no traceback is ever printed.
- Otherwise the node spins until its ``done`` is true and exits with its
  ``exit_code`` (the world: 1 if the mission failed; an agent: 2 if the
  world's UAV model disagrees with its own).
The executor is built before the node, so a signal that arrives once the node
is on the graph never meets a half-built executor. It is rclpy's EventsExecutor
(C++ event queue): a lockstep mission spends about a quarter less CPU than with
the SingleThreadedExecutor, which rebuilds its wait set in Python on every
callback. Its Jazzy version cannot hand a callback the message info, so no
callback asks for it.
"""
import signal
import sys

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.signals import SignalHandlerOptions

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class _Stop:
    requested = False


def _on_signal(signum, frame):
    _Stop.requested = True


def run(factory, package, args=None):
    """Build ``factory()`` and spin it until done or a signal; return the exit code."""
    _Stop.requested = False
    for s in STOP_SIGNALS:
        signal.signal(s, _on_signal)
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = executor = None
    try:
        executor = EventsExecutor()
        try:
            node = factory()
        except (ValueError, ParameterException) as exc:
            print(f"{package}: bad parameter: {exc}", file=sys.stderr)
            return 2
        executor.add_node(node)
        while not _Stop.requested and not node.done:
            executor.spin_once(timeout_sec=0.1)
        if _Stop.requested:
            getattr(node, "interrupted", lambda: None)()
            return 0
        getattr(node, "before_exit", lambda: None)()
        return node.exit_code
    except ExternalShutdownException:
        return 0
    finally:
        for s in STOP_SIGNALS:
            signal.signal(s, signal.SIG_IGN)
        if executor is not None:
            executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
