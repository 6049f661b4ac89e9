"""Conversions between uav_search_msgs and the ROS-free model types.

Decoders validate: they raise MessageError with a reason a node can log, and
never return a partial object.
"""
import array
import math

import shapely

from uav_search_msgs.msg import (ControlCommand, Detection, Observation, PlannedInputs, PolygonSet,
                                 SharedEstimate, TargetEstimate, UavState as UavStateMsg)

from .dynamics import UavState
from .estimator import Estimate
from .polygons import EMPTY, PolygonSetError, encode_members, from_wkb, members, summary, summary_of, to_wkb
from .tiles import TiledSets

MAX_TARGETS = 256
MAX_CONES = 64
MAX_INPUTS = 64


class MessageError(ValueError):
    """An incoming message that must be rejected; str() is the logged reason."""


def _finite(*values):
    return all(math.isfinite(float(v)) for v in values)


# --- polygon sets -----------------------------------------------------------------
def polygon_set_msg(geom):
    area, n, bounds = summary(geom)
    return PolygonSet(wkb=array.array("B", to_wkb(geom)), area=area, vertex_count=n, bounds=list(bounds))


def tiled_set_msg(pieces):
    """PolygonSet of one tiled set (a row of TiledSets.pieces): a GeometryCollection of its pieces."""
    pieces = pieces[~shapely.is_empty(pieces)]
    area, n, bounds = summary_of(pieces)
    return PolygonSet(wkb=array.array("B", encode_members(pieces)), area=area, vertex_count=n, bounds=list(bounds))


class SetDecoder:
    """Decodes PolygonSets, validating each distinct payload once.

    A set whose exact bytes were decoded before is reused whole (most sets do
    not change from one step to the next); otherwise each member whose
    canonical WKB was validated before is reused (same bytes, same polygon).
    The human-readable summary fields are checked against the payload always.
    """

    def __init__(self, region, capacity=50000, set_capacity=2048):
        self.region, self.capacity, self.set_capacity = region, capacity, set_capacity
        self._valid, self._sets = set(), {}

    def members(self, msg):
        """The set as an object array of validated members; raises MessageError."""
        data = bytes(msg.wkb)
        hit = self._sets.get(data)
        if hit is None:
            hit = self._decode(data)
            if len(self._sets) >= self.set_capacity:
                self._sets.clear()
            self._sets[data] = hit
        parts, (area, n, bounds) = hit
        scale = max(1.0, abs(area))
        if not (math.isclose(area, msg.area, rel_tol=1e-9, abs_tol=1e-6 * scale) and n == msg.vertex_count
                and all(math.isclose(p, q, abs_tol=1e-6) for p, q in zip(bounds, msg.bounds))):
            raise MessageError("polygon set rejected: area, vertex_count or bounds disagree with the payload")
        return parts

    def geometry(self, msg):
        """The set as one geometry (a Polygon, MultiPolygon or the empty set)."""
        parts = self.members(msg)
        if not len(parts):
            return EMPTY
        return parts[0] if len(parts) == 1 else shapely.union_all(parts)

    def _decode(self, data):
        if len(self._valid) > self.capacity:
            self._valid.clear()
        try:
            parts = members(from_wkb(data, self.region, known=self._valid))
        except PolygonSetError as exc:
            raise MessageError(f"polygon set rejected: {exc}") from None
        parts = parts[~shapely.is_empty(parts)] if len(parts) else parts
        return parts, summary_of(parts)


def polygon_set_from_msg(msg, region=None):
    """Decode and check one PolygonSet (no caching); raises MessageError."""
    return SetDecoder(region).geometry(msg)


# --- states and plans --------------------------------------------------------------
def state_msg(uav_id, step, s, stamp=None):
    m = UavStateMsg(uav_id=int(uav_id), step=int(step), flight_path_angle=s.flight_path_angle,
                    heading=s.heading, yaw_rate=s.yaw_rate, yaw_rate_derivative=s.yaw_rate_derivative)
    m.position.x, m.position.y, m.position.z = s.x, s.y, s.z
    if stamp is not None:
        m.header.stamp = stamp
    m.header.frame_id = "map"
    return m


def state_from_msg(m):
    vals = (m.position.x, m.position.y, m.position.z, m.flight_path_angle, m.heading, m.yaw_rate,
            m.yaw_rate_derivative)
    if not _finite(*vals):
        raise MessageError("state rejected: non-finite number")
    return UavState(*vals)


def plan_msg(uav_id, step, start, inputs, stamp=None):
    m = PlannedInputs(uav_id=int(uav_id), step=int(step), start_state=state_msg(uav_id, step, start, stamp),
                      inputs=[float(u) for u in inputs])
    m.header.frame_id = "map"
    if stamp is not None:
        m.header.stamp = stamp
    return m


def plan_from_msg(m):
    if len(m.inputs) > MAX_INPUTS:
        raise MessageError(f"plan rejected: {len(m.inputs)} inputs exceed {MAX_INPUTS}")
    if not _finite(*m.inputs):
        raise MessageError("plan rejected: non-finite input")
    return state_from_msg(m.start_state), tuple(float(u) for u in m.inputs)


def control_msg(uav_id, step, u, stamp=None):
    m = ControlCommand(uav_id=int(uav_id), step=int(step), input=float(u))
    if stamp is not None:
        m.header.stamp = stamp
    return m


# --- observations ---------------------------------------------------------------
def observation_msg(obs, neighbours, footprint, noise_bound, stamp=None):
    m = Observation(uav_id=obs.uav_id, step=obs.step, state=state_msg(obs.uav_id, obs.step, obs.state, stamp),
                    footprint=polygon_set_msg(footprint), neighbours=[int(n) for n in sorted(neighbours)])
    w1, w2 = noise_bound
    for j, (y1, y2) in sorted(obs.detections.items()):
        m.detections.append(Detection(target_id=int(j), measurement=[y1, y2],
                                      box=[y1 - w1, y2 - w2, y1 + w1, y2 + w2]))
    m.header.frame_id = "map"
    if stamp is not None:
        m.header.stamp = stamp
    return m


def detections_from_msg(m):
    out = {}
    for d in m.detections:
        if not _finite(*d.measurement):
            raise MessageError("observation rejected: non-finite measurement")
        out[int(d.target_id)] = (float(d.measurement[0]), float(d.measurement[1]))
    return out


# --- the atomic estimate ------------------------------------------------------------
def estimate_msg(sender_id, step, estimate, stamp=None):
    m = SharedEstimate(sender_id=int(sender_id), step=int(step))
    for j, geom in sorted(estimate.targets.items()):
        m.targets.append(TargetEstimate(target_id=int(j), set=polygon_set_msg(geom)))
    m.unexplored_sets = [tiled_set_msg(row) for row in estimate.unexplored.pieces]
    m.header.frame_id = "map"
    if stamp is not None:
        m.header.stamp = stamp
    return m


def estimate_from_msg(m, tiling, cone_count, decoder, max_vertices=250, tolerance=0.25):
    """Decode a whole SharedEstimate or raise: never a partial estimate."""
    if len(m.targets) > MAX_TARGETS:
        raise MessageError(f"estimate rejected: {len(m.targets)} targets exceed {MAX_TARGETS}")
    if len(m.unexplored_sets) != cone_count:
        raise MessageError(f"estimate rejected: {len(m.unexplored_sets)} unexplored sets, expected {cone_count}")
    targets = {}
    for t in m.targets:
        if int(t.target_id) in targets:
            raise MessageError(f"estimate rejected: target {t.target_id} listed twice")
        geom = decoder.geometry(t.set)
        if geom.is_empty:
            raise MessageError(f"estimate rejected: target {t.target_id} has an empty set")
        targets[int(t.target_id)] = geom
    sets = [decoder.members(p) for p in m.unexplored_sets]
    unexplored = TiledSets.from_members(tiling, sets, max_vertices=max_vertices, tolerance=tolerance)
    return Estimate(targets=targets, unexplored=unexplored)
