"""Conversions between uav_search_msgs and the ROS-free model types of one UAV:
states, plans, controls and detections (the estimate's: estimate_messages.py).

Decoders validate: they raise MessageError with a reason a node can log, and
never return a partial object.
"""
import math

from uav_search_msgs.msg import ControlCommand, PlannedInputs, UavState as UavStateMsg

from uav_search_agent.model.dynamics import UavState
from uav_search_agent.protocol.claims import Claims
from uav_search_agent.protocol.message_bounds import (STATE_FIELDS, check_claims, check_input, check_inputs,
                                                      check_seen, check_state, check_step, check_target_ids)
from uav_search_agent.model.polygons import plain
from uav_search_agent.protocol.wire import bounded
from uav_search_agent.ros.codec import MessageError

def _finite(*values):
    return all(math.isfinite(float(v)) for v in values)


def stamped(m, stamp=None):
    """``m`` with its header in the map frame and, if given, the stamp."""
    m.header.frame_id = "map"
    if stamp is not None:
        m.header.stamp = stamp
    return m


# --- states and plans --------------------------------------------------------------
def state_msg(uav_id, step, s, stamp=None):
    m = UavStateMsg(uav_id=int(uav_id), step=int(step), flight_path_angle=s.flight_path_angle,
                    heading=s.heading, yaw_rate=s.yaw_rate, yaw_rate_derivative=s.yaw_rate_derivative)
    m.position.x, m.position.y, m.position.z = s.x, s.y, s.z
    return stamped(m, stamp)


def state_from_msg(m, limits):
    """UavState of a message, inside the flight envelope of ``limits`` (a Limits)."""
    return UavState(*bounded(check_state, _state_fields(m), limits.bounds, limits.dynamics))


class Limits:
    """What a receiver holds inbound messages to (message_bounds): the bounds, the
    flight envelope (dynamics) and, for plans, how near the region they start."""

    def __init__(self, bounds, dynamics, seeker, region):
        self.bounds, self.dynamics, self.seeker, self.region = bounds, dynamics, seeker, region


def plan_msg(uav_id, step, start, inputs, stamp=None, claims=Claims()):
    """A PlannedInputs; ``claims``: the planner's tasks.Claims."""
    m = PlannedInputs(uav_id=int(uav_id), step=int(step), start_state=state_msg(uav_id, step, start, stamp),
                      inputs=[float(u) for u in inputs], claims=[int(t) for t in claims.tasks],
                      seen_uavs=[int(u) for u, _ in claims.seen], seen_steps=[int(s) for _, s in claims.seen])
    return stamped(m, stamp)


def plan_from_msg(m, limits):
    """(start state, inputs, tasks.Claims) of a PlannedInputs: the start state
    within reach of the region and in the envelope of ``limits``, the inputs,
    the claimed task ids and the news bounded."""
    lim = limits
    start = bounded(check_state, _state_fields(m.start_state), lim.bounds, lim.dynamics, lim.seeker, lim.region)
    inputs = bounded(check_inputs, list(m.inputs), lim.bounds, lim.dynamics)
    if not inputs:
        raise MessageError("plan rejected: no inputs")
    news = Claims(bounded(check_claims, list(m.claims), lim.bounds),
                  bounded(check_seen, list(m.seen_uavs), list(m.seen_steps), lim.bounds, int(m.step)))
    return UavState(*start), inputs, news


def _state_fields(m):
    return dict(zip(STATE_FIELDS, (m.position.x, m.position.y, m.position.z, m.flight_path_angle, m.heading,
                                   m.yaw_rate, m.yaw_rate_derivative)))


def control_from_msg(m, limits):
    """The input u of a ControlCommand, within the input bound."""
    return bounded(check_input, m.input, limits.bounds, limits.dynamics)


def control_msg(uav_id, step, u, stamp=None):
    m = ControlCommand(uav_id=int(uav_id), step=int(step), input=float(u))
    if stamp is not None:
        m.header.stamp = stamp
    return m


# --- observations ---------------------------------------------------------------
def step_of(m, bounds):
    """A message's step number, within bounds.max_step."""
    return bounded(check_step, m.step, bounds)


def detections_from_msg(m, noise_bound, bounds=None):
    """{target id: y} of an Observation. Each Detection.box must be y +- the
    receiver's noise bound [w] (eq. 5): a world that assumes another bound
    would break the guarantee, so its detections are refused."""
    if bounds is not None:
        bounded(check_target_ids, [d.target_id for d in m.detections], bounds)
    out = {}
    w1, w2 = noise_bound
    for d in m.detections:
        if not _finite(*d.measurement, *d.box):
            raise MessageError("observation rejected: non-finite measurement or box")
        y1, y2 = float(d.measurement[0]), float(d.measurement[1])
        want = (y1 - w1, y2 - w2, y1 + w1, y2 + w2)
        if any(abs(a - b) > 1e-6 * max(1.0, abs(b)) for a, b in zip(d.box, want)):
            raise MessageError(f"observation rejected: target {d.target_id}'s box {plain(d.box)} is not the "
                               f"measurement +- this UAV's noise bound {plain(noise_bound)}")
        if int(d.target_id) in out:
            raise MessageError(f"observation rejected: target {d.target_id} detected twice")
        out[int(d.target_id)] = (y1, y2)
    return out
