"""The world's metrics process (child_process.Child): decodes the estimates the
relay carried, as serialized SharedEstimate bytes, and measures each step
(metrics_worker.measure_step). Run as ``python -m uav_search_world.ros_metrics_child``.
"""
import sys

from rclpy.serialization import deserialize_message

from uav_search_agent.ros_codec import MessageError, SetDecoder
from uav_search_agent.ros_messages import estimate_from_msg
from uav_search_agent.tiles import Tiling
from uav_search_msgs.msg import SharedEstimate

from .child_process import serve
from .metrics_worker import measure_step


def make_handler(setup):
    """setup: (scenario, period, region, tile_size, cone_count)."""
    scenario, period, region, tile_size, cone_count = setup
    tiling = Tiling(region, tile_size)
    decoder, caches = SetDecoder(region, tiling), {}

    def decode(raw):
        return estimate_from_msg(deserialize_message(raw, SharedEstimate), tiling, cone_count, decoder)

    def handle(job):
        """job: (k, {uav: serialized estimate}, true states, with the sets row) -> (record, sets row, rejected)."""
        k, raws, states, with_sets = job
        decoded, rejected = {}, []
        for i, raw in sorted(raws.items()):
            try:
                decoded[i] = decode(raw)
            except MessageError as exc:
                rejected.append((i, str(exc)))
        return measure_step(k, period, decoded, scenario, caches, states, with_sets) + (rejected,)
    return handle


if __name__ == "__main__":
    sys.exit(serve(make_handler))
