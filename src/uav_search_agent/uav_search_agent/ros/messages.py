"""Conversions between uav_search_msgs and the ROS-free model types of one UAV:
states, plans, controls, detections and the atomic estimate.

Decoders validate: they raise MessageError with a reason a node can log, and
never return a partial object.
"""
import math

import numpy as np
import shapely

from uav_search_msgs.msg import (ControlCommand, EstimateSummary, PlannedInputs, SharedEstimate, TargetEstimate,
                                 UavState as UavStateMsg)

from uav_search_agent.model.dynamics import UavState
from uav_search_agent.protocol.message_bounds import (STATE_FIELDS, OutOfBounds, check_base_step, check_digest, check_input, check_inputs,
                             check_piece_index, check_state, check_step, check_target_ids)
from uav_search_agent.model.polygons import EMPTY, plain, summary, summary_of
from uav_search_agent.ros.codec import MessageError, polygon_set_msg, tiled_set_msg
from uav_search_agent.model.tiles import TiledSets

MAX_TARGETS = 256          # a hard cap where no bounds are given (the world's metrics)


def _finite(*values):
    return all(math.isfinite(float(v)) for v in values)


# --- states and plans --------------------------------------------------------------
def state_msg(uav_id, step, s, stamp=None):
    m = UavStateMsg(uav_id=int(uav_id), step=int(step), flight_path_angle=s.flight_path_angle,
                    heading=s.heading, yaw_rate=s.yaw_rate, yaw_rate_derivative=s.yaw_rate_derivative)
    m.position.x, m.position.y, m.position.z = s.x, s.y, s.z
    if stamp is not None:
        m.header.stamp = stamp
    m.header.frame_id = "map"
    return m


def state_from_msg(m, limits):
    """UavState of a message, inside the flight envelope of ``limits`` (a Limits)."""
    return UavState(*_bounded(check_state, _state_fields(m), limits.bounds, limits.dynamics))


class Limits:
    """What a receiver holds inbound messages to (message_bounds): the bounds, the
    flight envelope (dynamics) and, for plans, how near the region they start."""

    def __init__(self, bounds, dynamics, seeker, region):
        self.bounds, self.dynamics, self.seeker, self.region = bounds, dynamics, seeker, region


def _bounded(check, *args, **kwargs):
    try:
        return check(*args, **kwargs)
    except OutOfBounds as exc:
        raise MessageError(f"rejected: {exc}") from None


def plan_msg(uav_id, step, start, inputs, stamp=None):
    m = PlannedInputs(uav_id=int(uav_id), step=int(step), start_state=state_msg(uav_id, step, start, stamp),
                      inputs=[float(u) for u in inputs])
    m.header.frame_id = "map"
    if stamp is not None:
        m.header.stamp = stamp
    return m


def plan_from_msg(m, limits):
    """(start state, inputs) of a PlannedInputs: the start state within reach of
    the region and in the envelope of ``limits``, the inputs bounded."""
    lim = limits
    start = _bounded(check_state, _state_fields(m.start_state), lim.bounds, lim.dynamics, lim.seeker, lim.region)
    inputs = _bounded(check_inputs, list(m.inputs), lim.bounds, lim.dynamics)
    if not inputs:
        raise MessageError("plan rejected: no inputs")
    return UavState(*start), inputs


def _state_fields(m):
    return dict(zip(STATE_FIELDS, (m.position.x, m.position.y, m.position.z, m.flight_path_angle, m.heading,
                                   m.yaw_rate, m.yaw_rate_derivative)))


def control_from_msg(m, limits):
    """The input u of a ControlCommand, within the input bound."""
    return _bounded(check_input, m.input, limits.bounds, limits.dynamics)


def control_msg(uav_id, step, u, stamp=None):
    m = ControlCommand(uav_id=int(uav_id), step=int(step), input=float(u))
    if stamp is not None:
        m.header.stamp = stamp
    return m


# --- observations ---------------------------------------------------------------
def step_of(m, bounds):
    """A message's step number, within bounds.max_step."""
    return _bounded(check_step, m.step, bounds)


def detections_from_msg(m, noise_bound, bounds=None):
    """{target id: y} of an Observation. Each Detection.box must be y +- the
    receiver's noise bound [w] (eq. 5): a world that assumes another bound
    would break the guarantee, so its detections are refused."""
    if bounds is not None:
        _bounded(check_target_ids, [d.target_id for d in m.detections], bounds)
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


# --- the atomic estimate ------------------------------------------------------------
def estimate_msg(sender_id, step, estimate, stamp=None, encoder=None):
    """The SharedEstimate of an EstimateDelta (or of a whole Estimate: a full one);
    ``encoder`` (a SetEncoder the caller keeps) saves re-encoding pieces."""
    from uav_search_agent.estimation.estimate_delta import EstimateDelta, full_delta  # the world needs none
    delta = estimate if isinstance(estimate, EstimateDelta) else full_delta(step, estimate)
    m = SharedEstimate(sender_id=int(sender_id), step=int(step), full=delta.full,
                       base_step=int(step if delta.full else delta.base), state_digest=list(delta.digest))
    target_set = encoder.target_set if encoder is not None else polygon_set_msg
    for j, geom in sorted(delta.targets.items()):
        m.targets.append(TargetEstimate(target_id=int(j), set=target_set(geom)))
    rows = _sent_rows(delta)
    m.unexplored_sets = encoder.messages(rows) if encoder is not None else [tiled_set_msg(row) for row in rows]
    if not delta.full:
        m.pieces = [int(i) for i in delta.index]
    m.header.frame_id = "map"
    if stamp is not None:
        m.header.stamp = stamp
    return m


def _sent_rows(delta):
    """(L, T) pieces with the pieces sent in place, the empty set elsewhere."""
    rows = np.full(delta.shape, EMPTY, dtype=object)
    rows.flat[delta.index] = delta.pieces
    return rows


def delta_from_msg(m, tiling, cone_count, decoder, max_vertices=250, tolerance=0.25, bounds=None):
    """Decode a whole SharedEstimate (full or delta) as an EstimateDelta, or raise: never a partial one."""
    from uav_search_agent.estimation.estimate_delta import DIGEST_BYTES, EstimateDelta
    targets = _targets_from_msg(m, decoder, bounds)
    if len(m.unexplored_sets) != cone_count:
        raise MessageError(f"estimate rejected: {len(m.unexplored_sets)} unexplored sets, expected {cone_count}")
    digest = _bounded(check_digest, bytes(m.state_digest), DIGEST_BYTES)
    step, size = int(m.step), cone_count * len(tiling)
    if m.full:
        if m.base_step != step or len(m.pieces):
            raise MessageError("estimate rejected: a full estimate with a base step or a piece list")
        tiled = [decoder.tiled_members(p) for p in m.unexplored_sets]
        same_tiling = decoder.tiling == tiling
        unexplored = TiledSets.from_members(tiling, [parts for parts, _ in tiled],
                                            homes=[h for _, h in tiled] if same_tiling else None, normalized=True,
                                            max_vertices=max_vertices, tolerance=tolerance)
        return EstimateDelta(step, targets, None, np.arange(size), unexplored.pieces.ravel().copy(), digest,
                             unexplored.pieces.shape)
    base = _bounded(check_base_step, m.base_step, step)
    index = _bounded(check_piece_index, list(m.pieces), size)
    pieces = _delta_pieces(m, tiling, decoder, index)
    return EstimateDelta(step, targets, base, index, pieces, digest, (cone_count, len(tiling)))


def _delta_pieces(m, tiling, decoder, index):
    """The pieces at the listed flat indices: each member of unexplored_sets[l] must lie
    in one listed tile of cone l, at most one per tile; listed tiles without one are empty."""
    tiles = len(tiling)
    pieces = np.full(len(index), EMPTY, dtype=object)
    where = {int(i): k for k, i in enumerate(index)}
    for l, p in enumerate(m.unexplored_sets):
        parts, homes = decoder.tiled_members(p)
        if homes is None or decoder.tiling != tiling:
            homes = tiling.homes(shapely.bounds(parts)) if len(parts) else np.empty(0, dtype=np.int64)
        for g, t in zip(parts, homes):
            k = where.get(l * tiles + int(t)) if t >= 0 else None
            if k is None:
                raise MessageError(f"estimate rejected: a piece of cone {l + 1} outside the tiles listed for it")
            if pieces[k] is not EMPTY:
                raise MessageError(f"estimate rejected: two pieces of cone {l + 1} in tile {int(t)}")
            pieces[k] = g
    return pieces


def _targets_from_msg(m, decoder, bounds):
    if bounds is not None:
        _bounded(check_target_ids, [t.target_id for t in m.targets], bounds)
    if len(m.targets) > MAX_TARGETS:
        raise MessageError(f"estimate rejected: {len(m.targets)} targets exceed {MAX_TARGETS}")
    targets = {}
    for t in m.targets:
        if int(t.target_id) in targets:
            raise MessageError(f"estimate rejected: target {t.target_id} listed twice")
        geom = decoder.geometry(t.set)
        if geom.is_empty:
            raise MessageError(f"estimate rejected: target {t.target_id} has an empty set")
        targets[int(t.target_id)] = geom
    return targets


def estimate_from_msg(m, tiling, cone_count, decoder, max_vertices=250, tolerance=0.25, bounds=None):
    """Decode a whole, full SharedEstimate as an Estimate or raise (a delta needs
    the receiver's mirror: delta_from_msg and estimate_delta.DeltaReceiver)."""
    from uav_search_agent.estimation.estimator import Estimate
    if not m.full:
        raise MessageError("estimate rejected: a delta estimate where a full one is needed")
    delta = delta_from_msg(m, tiling, cone_count, decoder, max_vertices, tolerance, bounds)
    pieces = delta.pieces.reshape(cone_count, len(tiling))
    return Estimate(targets=delta.targets, unexplored=TiledSets(tiling, pieces, max_vertices, tolerance))


# --- the readable summary -------------------------------------------------------------
def estimate_summary_msg(uav_id, step, estimate, unexplored_area, stamp=None):
    """EstimateSummary of an estimate (targets, unexplored): one line per cone
    and per target; ``unexplored_area`` is phi(Xbar_i), computed by the caller."""
    m = EstimateSummary(uav_id=int(uav_id), step=int(step), unexplored_area=float(unexplored_area),
                        targets_listed=len(estimate.targets))
    for l, row in enumerate(estimate.unexplored.pieces):
        area, n, bounds = summary_of(row)
        m.unexplored_sets.append(f"cone {l + 1}: {area:.1f} m^2, {n} vertices, bounds {plain(bounds)} m")
    for j, geom in sorted(estimate.targets.items()):
        area, _, bounds = summary(geom)
        m.target_sets.append(f"target {j}: {area:.1f} m^2, bounds {plain(bounds)} m")
    m.header.frame_id = "map"
    if stamp is not None:
        m.header.stamp = stamp
    return m
