"""The flood benchmark's flooder (flood.py starts it on the mission's domain):
``python -m uav_search_tools.flooder_node replay|junk RATE`` sends until killed.
  replay   genuine signed estimates captured from the domain: UAV 1's onto
           /uav1/outbox/estimate, UAV 2's onto /uav1/inbox/estimate
  junk     small unsigned CDR-shaped messages on every topic UAV 1's agent and
           the world subscribe for UAV 1
  unheard  the same junk on the same topics of UAV 9, whom no node of a default
           mission subscribes: what is left is the flooder's own CPU
RATE: messages per second per topic; 0: as fast as one publisher can.
"""
import sys
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor

import uav_search_msgs.msg as msgs
from uav_search_agent.ros.qos import STEP

TOPICS_OF_UAV1 = (("observation", "Observation"), ("inbox/estimate", "SharedEstimate"),
                  ("inbox/plan", "PlannedInputs"), ("control", "ControlCommand"),
                  ("outbox/estimate", "SharedEstimate"), ("outbox/plan", "PlannedInputs"))
JUNK = b"\x00\x01\x00\x00" + bytes(range(60))          # CDR-shaped, unsigned


def flooder(kind, rate):
    rclpy.init()
    node = rclpy.create_node("flooder")
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    captured = {1: [], 2: []}
    if kind == "replay":
        for i in (1, 2):
            node.create_subscription(msgs.SharedEstimate, f"/uav{i}/outbox/estimate",
                                     lambda raw, i=i: captured[i].append(raw), STEP, raw=True)
        pubs = [(node.create_publisher(msgs.SharedEstimate, "/uav1/outbox/estimate", STEP), 1),
                (node.create_publisher(msgs.SharedEstimate, "/uav1/inbox/estimate", STEP), 2)]
    else:
        uav = 9 if kind == "unheard" else 1
        pubs = [(node.create_publisher(getattr(msgs, cls), f"/uav{uav}/{topic}", STEP), None)
                for topic, cls in TOPICS_OF_UAV1]
    sent, t0 = 0, None
    while True:
        ex.spin_once(timeout_sec=0)
        if kind == "replay" and not (captured[1] and captured[2]):
            ex.spin_once(timeout_sec=0.05)
            continue
        t0 = time.monotonic() if t0 is None else t0
        for pub, source in pubs:
            pub.publish(JUNK if source is None else captured[source][sent % len(captured[source])])
        sent += 1
        if rate > 0:
            time.sleep(max(0.0, t0 + sent / rate - time.monotonic()))


if __name__ == "__main__":
    sys.exit(flooder(sys.argv[1], float(sys.argv[2])))
