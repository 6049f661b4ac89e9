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
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message

from uav_search_agent.ros_main import run
from uav_search_msgs.msg import CommunicationGraph

from . import recording

QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)


def message_class(msgtype):
    """The rclpy class of 'pkg/msg/Name'."""
    import importlib
    pkg, _, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


class RecorderNode(Node):
    def __init__(self, **kwargs):
        super().__init__("recorder", **kwargs)
        p = {n: self.declare_parameter(n, d).value for n, d in (
            ("output", "mission_bag"), ("storage", "mcap"), ("fleet", [1, 2, 3, 4]), ("steps", 0),
            ("publish_truth", True))}
        if not isinstance(p["steps"], int) or p["steps"] < 0:
            raise ValueError(f"steps must be an integer >= 0, got {p['steps']!r}")
        if not p["fleet"] or any(not isinstance(i, int) or i < 1 for i in p["fleet"]):
            raise ValueError(f"fleet must be a list of UAV ids >= 1, got {p['fleet']!r}")
        recording.storage_plugin(p["storage"])           # refuses an unknown storage now
        self.fleet, self.steps, self.truth = list(p["fleet"]), p["steps"], p["publish_truth"]
        store = recording.typestore()
        self.writer = recording.open_writer(p["output"], p["storage"])
        self.output = p["output"]
        self.counts, self.edges = {}, []
        self.connections = {}
        self.finished = False
        for topic, msgtype in recording.mission_topics(self.fleet):
            self.connections[topic] = self.writer.add_connection(topic, msgtype, typestore=store)
            self.create_subscription(message_class(msgtype), topic,
                                     lambda raw, topic=topic: self.on_message(topic, raw), QOS, raw=True)
        self.get_logger().info(f"recording {len(self.connections)} topics to {self.output} ({p['storage']})")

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


def spin_until_complete(node, executor):
    import rclpy
    while rclpy.ok() and not node.finished:
        executor.spin_once(timeout_sec=0.1)
    return 0


def main(args=None):
    return run(RecorderNode, "uav_search_tools", spin=spin_until_complete, args=args)


if __name__ == "__main__":
    sys.exit(main())
