"""The ``main()`` shared by the uav-search nodes: init, build, spin, shut down.

A bad parameter (ValueError while building the node) exits with code 2 and
one clear line on stderr; Ctrl-C or SIGTERM, even during start-up, exits
quietly.
"""
import sys

import rclpy
from rclpy.executors import ExternalShutdownException


def run(factory, package, spin=None, args=None):
    """Build ``factory()`` and spin it (or call ``spin(node)``); return the exit code."""
    rclpy.init(args=args)
    node = None
    try:
        try:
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
            return (spin or _spin_forever)(node)
        except Exception:
            if not rclpy.ok():      # a callback ran into the shutdown a signal started
                return 0
            raise
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


def _spin_forever(node):
    rclpy.spin(node)
    return 0
