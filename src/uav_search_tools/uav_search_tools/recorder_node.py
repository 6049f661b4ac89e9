"""``record``: a ROS 2 node that writes every topic of a mission to a rosbag2
recording (MCAP or sqlite3) as the serialized bytes it receives.

Parameters: ``output`` (the recording directory, must not exist), ``storage``
(mcap | sqlite3), ``fleet`` (UAV ids), ``steps`` (the mission's length; 0:
record until stopped), ``publish_truth`` (whether the world publishes its
ground truth), ``keystore`` (the mission's).

With ``steps``, the recorder stops by itself once it holds the world's end and
every message of every step flown (the inboxes counted from the recorded
communication graph). The end is the world's MissionState FINISHED, verified
with the keystore: its step says how many steps were flown (fewer than
``steps`` when the mission stops once certified); what is still missing
END_GRACE s after it (a lost UAV's messages) is named in the log. Without a
keystore, or when the world leaves without a word, the world's leaving ends it.
A recording is closed properly on Ctrl-C or SIGTERM as well.
"""
import sys
import time

from rclpy.node import Node
from rclpy.serialization import deserialize_message

from uav_search_agent.params_io import build
from uav_search_agent.protocol.cdr_head import HeadError, read_head
from uav_search_agent.protocol.signing import WORLD_ID, SignatureError, load_verifier
from uav_search_agent.ros.main import help_front, run
from uav_search_agent.ros.params import declare_all
from uav_search_agent.ros.qos import latched, monitor
from uav_search_msgs.msg import CommunicationGraph, MissionState

from . import recording
from .parameters import RECORDER_DOCS, RecorderParams

END_GRACE = 3.0        # s after the world's end that a recording waits for the messages still due


def subscription_qos(topic, steps):
    """The QoS the recorder subscribes with: latched where the world latches (recording.LATCHED)."""
    is_latched, depth = recording.durability(topic, steps)
    return latched(depth) if is_latched else monitor(depth)


def message_class(msgtype):
    """The rclpy class of 'pkg/msg/Name'."""
    import importlib
    pkg, _, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


class RecorderNode(Node):
    def __init__(self, **kwargs):
        super().__init__("recorder", **kwargs)
        p = build(RecorderParams(), declare_all(self, RecorderParams(), RECORDER_DOCS))
        recording.storage_plugin(p.storage)           # refuses an unknown storage now
        self.fleet, self.steps, self.truth, self.keystore = list(p.fleet), p.steps, p.publish_truth, p.keystore
        store = recording.typestore()
        self.writer = recording.open_writer(p.output, p.storage)
        self.output = p.output
        self.counts, self.edges = {}, []
        self.connections = {}
        self.finished = False
        self.ended = None           # (steps flown, status, monotonic time) once the world's FINISHED is recorded
        self.world_seen = False     # the world's MissionState was heard (verified; any, without a keystore)
        self._verifier = None
        for topic, msgtype in recording.mission_topics(self.fleet):
            self.connections[topic] = self.writer.add_connection(
                topic, msgtype, typestore=store, offered_qos_profiles=recording.offered_qos(topic, self.steps))
            self.create_subscription(message_class(msgtype), topic,
                                     lambda raw, topic=topic: self.on_message(topic, raw),
                                     subscription_qos(topic, self.steps), raw=True)
        self.get_logger().info(f"recording {len(self.connections)} topics to {self.output} ({p.storage})")

    def on_message(self, topic, raw):
        if self.finished:
            return
        self.writer.write(self.connections[topic], time.time_ns(), raw)
        self.counts[topic] = self.counts.get(topic, 0) + 1
        if topic == "/world/communication_graph":
            g = deserialize_message(raw, CommunicationGraph)
            self.edges.append(list(zip(g.edge_a, g.edge_b)))
        elif topic == recording.MISSION_TOPIC[0] and self.steps and self.ended is None:
            self.ended = self.world_end(raw)
        if self.ended is not None and not self.missing(self.ended[0]):
            self.finish(f"recording complete ({self.ended[1]} after {self.ended[0]} steps)")

    def world_end(self, raw):
        """(steps flown, status, now) of a MissionState FINISHED signed by the world, else None."""
        try:
            head = read_head(raw, "mission")
            self._verifier = self._verifier or load_verifier(self.keystore)
            self._verifier.verify("mission", WORLD_ID, head.step, head.signed, head.signature)
        except (HeadError, SignatureError, ValueError, OSError):
            self.world_seen = self.world_seen or not self.keystore
            return None         # not the world's (or no keystore): only the world's leaving ends the recording
        self.world_seen = True
        m = deserialize_message(raw, MissionState)
        return (min(int(m.step), self.steps), m.status, time.monotonic()) if m.state == MissionState.FINISHED else None

    def missing(self, steps):
        """{topic: messages still due} for a recording of ``steps`` steps."""
        if len(self.edges) < steps:
            return {"/world/communication_graph": steps - len(self.edges)}
        want = recording.expected_counts(self.fleet, steps, recording.graph_degrees(self.edges[:steps]), self.truth)
        return {t: n - self.counts.get(t, 0) for t, n in want.items() if self.counts.get(t, 0) < n}

    def check_end(self):
        """END_GRACE s after the world's end, or once the world left: close with what is held."""
        if self.finished or not self.steps:
            return
        if self.ended is not None and time.monotonic() - self.ended[2] >= END_GRACE:
            short = self.missing(self.ended[0])
            self.finish(f"recording closed {END_GRACE:g} s after the mission ended ({self.ended[1]} after "
                        f"{self.ended[0]} steps); never sent: {sum(short.values())} message(s) on "
                        f"{', '.join(sorted(short))}")
        elif self.ended is None and self.world_seen and not self.count_publishers(recording.MISSION_TOPIC[0]):
            self.finish(f"recording closed: the world left after {len(self.edges)} step(s)")

    def finish(self, reason="recording closed"):
        if not self.finished:
            self.finished = True
            self.writer.close()
            self.get_logger().info(f"{reason}: {sum(self.counts.values())} messages in {self.output}")

    def destroy_node(self):
        self.finish()
        super().destroy_node()


    # ros.main.run: spin until complete; a signal closes the recording as it is
    exit_code = 0

    @property
    def done(self):
        """ros.main.run asks this every 0.1 s: the end is checked then, with no timer in the node."""
        self.check_end()
        return self.finished

    def interrupted(self):
        self.finish()


def main(args=None):
    help_front("record", __doc__, RecorderParams(), RECORDER_DOCS, args)
    return run(RecorderNode, "uav_search_tools", args=args)


if __name__ == "__main__":
    sys.exit(main())
