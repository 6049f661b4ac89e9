"""The world's metrics process (child_process.Child): decodes the estimates the
relay carried, as serialized SharedEstimate bytes, applies each to its mirror of
its UAV (estimate_delta: the world hears every estimate a UAV sends, in step
order) and measures each step (metrics_worker.measure_step) on the whole states.
A UAV whose mirror has a gap is left out of that step's measure (counted as
unmeasured): the world never measures a partial, shrunk, state.
Run as ``python -m uav_search_world.ros_metrics_child``.
"""
import sys

from rclpy.serialization import deserialize_message

from uav_search_agent.estimation.estimate_delta import DeltaReceiver
from uav_search_agent.ros.codec import MessageError, SetDecoder
from uav_search_agent.ros.messages import delta_from_msg
from uav_search_agent.model.tiles import Tiling
from uav_search_msgs.msg import SharedEstimate

from .child_process import serve
from .metrics_worker import measure_step


def make_handler(setup):
    """setup: (scenario, period, estimator parameters, cone_count)."""
    scenario, period, est, cone_count = setup
    tiling = Tiling(est.region, est.tile_size)
    decoder, caches = SetDecoder(est.region, tiling), {}
    mirrors = DeltaReceiver(tiling, cone_count, est.max_vertices, est.simplify_tolerance)

    def handle(job):
        """job: (k, {uav: serialized estimate}, true states, with the sets row) ->
        (record, sets row, [(uav, reason)] rejected, [uav] unmeasured)."""
        k, raws, states, with_sets = job
        decoded, rejected, unmeasured = {}, [], []
        for i, raw in sorted(raws.items()):
            try:
                delta = delta_from_msg(deserialize_message(raw, SharedEstimate), tiling, cone_count, decoder)
            except MessageError as exc:
                rejected.append((i, str(exc)))
                continue
            estimate, complete = mirrors.receive(i, delta)
            if complete:
                decoded[i] = estimate
            else:
                unmeasured.append(i)
        return measure_step(k, period, decoded, scenario, caches, states, with_sets) + (rejected, unmeasured)
    return handle


if __name__ == "__main__":
    sys.exit(serve(make_handler))
