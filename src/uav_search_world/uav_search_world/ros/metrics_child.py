"""The world's metrics process (child_process.Child): decodes the estimates the
relay carried, as serialized SharedEstimate bytes, into its estimate stream
(estimation/stream.py: a mirror of each UAV; the world hears every estimate a
UAV sends, in step order) and measures each step (metrics_worker.measure_step)
on the whole states. A UAV whose mirror has a gap is left out of that step's
measure (counted as unmeasured): the world never measures a partial, shrunk, state.
Run as ``python -m uav_search_world.ros.metrics_child``.
"""
import sys

from rclpy.serialization import deserialize_message

from uav_search_agent.estimation.stream import EstimateStream
from uav_search_agent.protocol.wire import MessageError
from uav_search_msgs.msg import SharedEstimate

from uav_search_world.child_process import serve
from uav_search_world.metrics_worker import measure_step


def make_handler(setup):
    stream, caches = EstimateStream(setup.estimator, setup.cone_count, setup.bounds), {}

    def handle(job):
        """job: (k, {uav: serialized estimate}, true states, with the sets row) ->
        (record, sets row, [(uav, reason)] rejected, [uav] unmeasured)."""
        k, raws, states, with_sets = job
        decoded, rejected, unmeasured = {}, [], []
        for i, raw in sorted(raws.items()):
            try:
                estimate, complete = stream.receive(i, deserialize_message(raw, SharedEstimate))
            except MessageError as exc:
                rejected.append((i, str(exc)))
                continue
            if complete:
                decoded[i] = estimate
            else:
                unmeasured.append(i)
        return measure_step(k, setup.period, decoded, setup.scenario, caches, states, with_sets) + (rejected, unmeasured)
    return handle


if __name__ == "__main__":
    sys.exit(serve(make_handler))
