"""``record``: a ROS 2 node that writes every topic of a mission to a rosbag2
recording (MCAP or sqlite3) as the serialized bytes it receives.

Parameters: ``output`` (the recording directory, must not exist), ``storage``
(mcap | sqlite3), ``fleet`` (UAV ids), ``steps`` (the mission's length: the
recorder stops by itself once it holds every message of every step, the
inboxes counted from the recorded communication graph; 0: until stopped),
``publish_truth`` (whether the world publishes its ground truth).
A recording is closed properly on Ctrl-C or SIGTERM as well.
"""
import sys
import time

from rclpy.node import Node
from rclpy.serialization import deserialize_message

from uav_search_agent.params_io import build
from uav_search_agent.ros.main import help_front, run
from uav_search_agent.ros.params import declare_all
from uav_search_agent.ros.qos import latched, monitor
from uav_search_msgs.msg import CommunicationGraph

from . import recording
from .parameters import RECORDER_DOCS, RecorderParams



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
        self.fleet, self.steps, self.truth = list(p.fleet), p.steps, p.publish_truth
        store = recording.typestore()
        self.writer = recording.open_writer(p.output, p.storage)
        self.output = p.output
        self.counts, self.edges = {}, []
        self.connections = {}
        self.finished = False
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
        if self.steps and self.complete():
            self.finish()

    def complete(self):
        if len(self.edges) < self.steps:
            return False
        want = recording.expected_counts(self.fleet, self.steps, recording.graph_degrees(self.edges), self.truth)
        return all(self.counts.get(t, 0) >= n for t, n in want.items())

    def finish(self):
        if not self.finished:
            self.finished = True
            self.writer.close()
            self.get_logger().info(f"recording complete: {sum(self.counts.values())} messages in {self.output}")

    def destroy_node(self):
        self.finish()
        super().destroy_node()


    # ros.main.run: spin until complete; a signal closes the recording as it is
    exit_code = 0

    @property
    def done(self):
        return self.finished

    def interrupted(self):
        self.finish()


def main(args=None):
    help_front("record", __doc__, RecorderParams(), RECORDER_DOCS, args)
    return run(RecorderNode, "uav_search_tools", args=args)


if __name__ == "__main__":
    sys.exit(main())
