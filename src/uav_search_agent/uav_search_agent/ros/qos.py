"""The QoS profiles of uav-search's topics, in one place.

- ``STEP``: the per-step traffic (observations, estimates, plans, controls):
  reliable, a history deep enough for a few steps of every UAV. KEEP_LAST: a
  queue a flood fills drops its oldest sample, never the newest; the nodes take
  each sample for a head lookup (protocol/admission.py), so they drain a flood
  of one publisher faster than it fills (docs/security.md, Floods).
- ``latched(depth)``: transient local, so that a subscriber that joins late
  (``ros2 topic echo`` started after the world) still gets the last ``depth``
  messages: /world/mission (depth 1) and /world/metrics (the whole mission).
- ``monitor(depth)``: reliable, volatile, for tools that keep up live.
"""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

STEP = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)


def latched(depth=1):
    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def monitor(depth):
    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
