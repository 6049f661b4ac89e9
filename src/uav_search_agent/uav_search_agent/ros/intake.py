"""A node's untrusted subscriptions, taken in batches: one place for every node (docs/security.md, Floods).

Anybody on the domain can publish on the topics a node subscribes to, as fast as
one publisher can (tens of thousands of samples a second). Subscribed the usual
way, every sample that arrives costs the executor one event: a turn of the spin
loop and a Python callback, even for a sample that KEEP_LAST overwrote before it
was taken (measured: a spin per arrival, 25-35 us each), and the step's own
messages wait behind the flood in the executor's queue.

Here the subscriptions belong to a second node of the same context that no
executor spins. A watcher thread waits on them (a wait set, without the GIL)
and, once any has a sample, triggers one guard condition of the node and waits
until the node has drained them. The node's callback takes, from each
subscription, at most ``batch`` samples (raw bytes) and hands each to its
handler; what is left wakes the watcher again at once, after the executor's
other queued work (timers, the step). So a flood costs one executor event per
batch, not per sample, and cannot hold up the step by more than one batch; the
handlers drop what they can on the head (protocol/inbound.py).
"""
import threading

from rclpy.node import Node
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

BATCH = 64              # samples taken from one subscription per drain
WATCH_TIMEOUT = 0.2     # s: the watcher's wait, so that it notices close()


class Intake:
    def __init__(self, node, batch=BATCH):
        self.node, self.batch = node, batch
        self._intake = Node(
            f"{node.get_name()}_intake", namespace=node.get_namespace(), context=node.context,
            start_parameter_services=False, enable_rosout=False)
        self._subs = []                 # (subscription, message class, handler)
        self._drained = threading.Event()
        self._stop = False
        self._guard = node.create_guard_condition(self.drain)
        self._thread = None

    def subscribe(self, cls, topic, handler, qos):
        """``handler(raw)`` for every sample of ``topic`` (resolved in the node's namespace)."""
        sub = self._intake.create_subscription(cls, topic, _never_called, qos, raw=True)
        self._subs.append((sub, cls, handler))

    def start(self):
        """Watch the subscriptions (after the last ``subscribe``)."""
        self._thread = threading.Thread(target=self._watch, name="intake", daemon=True)
        self._thread.start()

    def drain(self):
        """Take up to ``batch`` samples of each subscription, each to its handler; then let the watcher wait again."""
        try:
            for sub, cls, handler in self._subs:
                take = sub.handle.take_message
                for _ in range(self.batch):
                    got = take(cls, True)
                    if got is None:
                        break
                    handler(got[0])
        finally:
            self._drained.set()

    def _watch(self):
        try:
            self._watch_until_closed()
        except Exception:           # the context was shut down under the wait: nothing left to watch
            pass

    def _watch_until_closed(self):
        wait_set = _rclpy.WaitSet(len(self._subs), 0, 0, 0, 0, 0, self.node.context.handle)
        timeout = int(WATCH_TIMEOUT * 1e9)
        while not self._stop:
            wait_set.clear_entities()
            for sub, _, _ in self._subs:
                wait_set.add_subscription(sub.handle)
            wait_set.wait(timeout)
            if self._stop or not wait_set.get_ready_entities("subscription"):
                continue
            self._drained.clear()
            self._guard.trigger()
            while not (self._drained.wait(WATCH_TIMEOUT) or self._stop):
                pass

    def close(self):
        """Stop the watcher and destroy the subscriptions (before the node is destroyed)."""
        self._stop = True
        if self._thread is not None:
            self._thread.join()
        self._intake.destroy_node()


def _never_called(_raw):
    raise AssertionError("intake subscriptions are taken by Intake.drain, not by an executor")
