"""The ``main()`` shared by the uav-search nodes: init, build, spin, shut down.

- A bad parameter (ValueError or a ROS parameter exception while building the
  node) exits with code 2 and one clear line on stderr.
- SIGINT or SIGTERM, once or many times, even during start-up: the node stops
  spinning, calls its ``interrupted()`` (the world writes what it has, marked
  "interrupted") and exits 0 at once (os._exit, after flushing stdout and
  stderr): no node or DDS teardown and no interpreter finalization, which took
  3-10 s per process with 17 processes on a busy machine, beyond launch's
  SIGINT grace (5 s). With ``stop_mid_callback`` (the agents: nothing of theirs
  needs a finished callback) the signal handler does this itself, even in the
  middle of a callback; otherwise (the world, the recorder) the callback under
  way finishes first, so what is written is consistent. Further signals during
  the shutdown are ignored, so no traceback is ever printed.
- Otherwise the node spins until its ``done`` is true and exits with its
  ``exit_code`` (the world: 1 if the mission failed; an agent: 2 if the
  world's UAV model disagrees with its own).
The executor is built before the node, so a signal that arrives once the node
is on the graph never meets a half-built executor. It is rclpy's EventsExecutor
(C++ event queue): a lockstep mission spends about a quarter less CPU than with
the SingleThreadedExecutor, which rebuilds its wait set in Python on every
callback. Its Jazzy version cannot hand a callback the message info, so no
callback asks for it. It spins in ``spin_until_future_complete`` (of a future
never done, returning every 0.1 s to check ``done`` and the signals), not in
``spin_once``: that is one Python turn per event, and an event per arriving
sample, even one KEEP_LAST overwrote before it was taken; under a flood at the
most one publisher can send it took a sample for 40-50 us, this for 21-23 us
(docs/security.md, Floods).
"""
import argparse
import dataclasses
import os
import signal
import sys

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class _Stop:
    requested = False
    at_once = False          # the handler ends the process itself (stop_mid_callback)
    node = None


def _on_signal(signum, frame):
    if _Stop.requested:
        return
    _Stop.requested = True
    if _Stop.at_once:
        _exit_interrupted(_Stop.node)


def _exit_interrupted(node):
    """The node's interrupted(), then exit 0 without any teardown."""
    for s in STOP_SIGNALS:
        signal.signal(s, signal.SIG_IGN)
    if node is not None:
        getattr(node, "interrupted", lambda: None)()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)


def help_front(prog, doc, defaults, docs, argv=None):
    """``--help`` of a node run as a command (watch, record): argparse prints its
    docstring and parameters and exits 0 before anything starts; every other
    argument (``--ros-args -p name:=value ...``) is left to rclpy."""
    argv = sys.argv[1:] if argv is None else list(argv)
    own = argv[:argv.index("--ros-args")] if "--ros-args" in argv else argv
    rows = [f"  {f.name} (default {getattr(defaults, f.name)!r}): {docs[f.name].describe()} "
            f"{docs[f.name].range_text()}".rstrip() for f in dataclasses.fields(defaults)]
    ap = argparse.ArgumentParser(prog=prog, description=doc, formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="parameters (--ros-args -p name:=value):\n" + "\n".join(rows))
    ap.parse_known_args(own)


def run(factory, package, args=None, stop_mid_callback=False):
    """Build ``factory()`` and spin it until done or a signal; return the exit code
    (after a signal the process ends in here, exit code 0)."""
    _Stop.requested, _Stop.at_once, _Stop.node = False, stop_mid_callback, None
    for s in STOP_SIGNALS:
        signal.signal(s, _on_signal)
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = executor = None
    try:
        executor = EventsExecutor()
        try:
            node = _Stop.node = factory()
        except (ValueError, ParameterException) as exc:
            print(f"{package}: bad parameter: {exc}", file=sys.stderr)
            return 2
        executor.add_node(node)
        never = Future()            # returns every 0.1 s; in between every event is handled in C++
        while not _Stop.requested and not node.done:
            executor.spin_until_future_complete(never, timeout_sec=0.1)
        if _Stop.requested:
            _exit_interrupted(node)
        getattr(node, "before_exit", lambda: None)()
        return node.exit_code
    except ExternalShutdownException:
        return 0
    finally:
        for s in STOP_SIGNALS:
            signal.signal(s, signal.SIG_IGN)
        if _Stop.requested:          # a signal during start-up (the factory, or before it)
            _exit_interrupted(node)
        if executor is not None:
            executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
