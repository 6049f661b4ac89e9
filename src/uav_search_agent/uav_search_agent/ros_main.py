"""The ``main()`` shared by the uav-search nodes: init, build, spin, shut down.

A bad parameter (ValueError while building the node) exits with code 2 and
one clear line on stderr; Ctrl-C or SIGTERM, even during start-up, exits
quietly. The executor is built before the node, so a signal that arrives once
the node is on the graph never meets a half-built executor.
"""
import sys

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor


def run(factory, package, spin=None, args=None):
    """Build ``factory()`` and spin it (or call ``spin(node, executor)``); return the exit code."""
    rclpy.init(args=args)
    node = executor = None
    try:
        try:
            executor = SingleThreadedExecutor()
            node = factory()
        except ValueError as exc:
            if rclpy.ok():
                print(f"{package}: bad parameter: {exc}", file=sys.stderr)
                return 2
            return 0
        except Exception:
            if not rclpy.ok():      # shut down by a signal while starting up
                return 0
            raise
        try:
            executor.add_node(node)
            return (spin or _spin_forever)(node, executor)
        except Exception:
            if not rclpy.ok():      # a callback ran into the shutdown a signal started
                return 0
            raise
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    finally:
        if executor is not None:
            executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


def _spin_forever(node, executor):
    executor.spin()
    return 0
