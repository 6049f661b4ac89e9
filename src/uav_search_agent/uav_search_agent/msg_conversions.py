"""Conversions between uav_search_msgs and the ROS-free model types.

Decoders validate: they raise MessageError with a reason a node can log, and
never return a partial object.
"""
import array
import math

import numpy as np
import shapely

from uav_search_msgs.msg import (ControlCommand, Detection, MissionMetrics, Observation, PlannedInputs,
                                 PolygonSet, SharedEstimate, TargetEstimate, UavState as UavStateMsg)

from .dynamics import UavState
from .estimator import Estimate
from .polygons import (EMPTY, PolygonSetError, check_members, encode_members, member_payloads, summary, summary_of,
                       to_wkb, vertex_counts)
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


class SetEncoder:
    """Encodes tiled sets as tiled_set_msg does, byte for byte, remembering each
    piece's WKB and summary by identity: pieces are immutable and most do not
    change from one step to the next. Only the pieces of the last call are kept."""

    def __init__(self):
        self._pieces = {}

    def messages(self, pieces):
        """One PolygonSet per row of the (L, T) object array ``pieces``."""
        rows = [row[~shapely.is_empty(row)] for row in pieces]
        known = {}
        for g in (g for row in rows for g in row):
            e = self._pieces.get(id(g))
            if e is not None and e[0] is g:
                known[id(g)] = e
        new = list({id(g): g for row in rows for g in row if id(g) not in known}.values())  # by identity
        if new:
            geoms = np.array(new, dtype=object)
            wkbs = shapely.to_wkb(geoms, output_dimension=2, byte_order=1, flavor="iso")
            areas, counts, bounds = shapely.area(geoms), vertex_counts(geoms), shapely.bounds(geoms)
            for k, g in enumerate(new):
                known[id(g)] = (g, wkbs[k], areas[k], int(counts[k]), bounds[k])
        self._pieces = known
        return [self._message([known[id(g)] for g in row]) for row in rows]

    @staticmethod
    def _message(entries):
        if not entries:
            return PolygonSet(wkb=array.array("B"), area=0.0, vertex_count=0, bounds=[0.0] * 4)
        _, wkbs, areas, counts, bounds = zip(*entries)
        b = np.array(bounds)
        data = b"\x01" + (7).to_bytes(4, "little") + len(entries).to_bytes(4, "little") + b"".join(wkbs)
        return PolygonSet(wkb=array.array("B", data), area=float(np.array(areas).sum()), vertex_count=sum(counts),
                          bounds=[float(b[:, 0].min()), float(b[:, 1].min()), float(b[:, 2].max()), float(b[:, 3].max())])


class SetDecoder:
    """Decodes PolygonSets, validating each distinct payload once.

    A set whose exact bytes were decoded before is reused whole (most sets do
    not change from one step to the next); otherwise the payload is sliced
    into its members' WKB (polygons.member_payloads) and each member seen
    before is reused (same bytes, same validated polygon).
    With a ``tiling``, each member also remembers its home tile. The
    human-readable summary fields are checked against the payload always.
    """

    def __init__(self, region, tiling=None, capacity=50000, set_capacity=2048):
        self.region, self.tiling = region, tiling
        self.capacity, self.set_capacity = capacity, set_capacity
        self._members, self._sets = {}, {}

    def members(self, msg):
        """The set as an object array of validated members; raises MessageError."""
        return self._lookup(msg)[0]

    def tiled_members(self, msg):
        """(members, home tile of each or None); raises MessageError."""
        parts, _, homes = self._lookup(msg)
        return parts, homes

    def geometry(self, msg):
        """The set as one geometry (a Polygon, MultiPolygon or the empty set)."""
        parts = self.members(msg)
        if not len(parts):
            return EMPTY
        return parts[0] if len(parts) == 1 else shapely.union_all(parts)

    def _lookup(self, msg):
        data = bytes(msg.wkb)
        hit = self._sets.get(data)
        if hit is None:
            hit = self._decode(data)
            if len(self._sets) >= self.set_capacity:
                self._sets.clear()
            self._sets[data] = hit
        parts, (area, n, bounds), _ = hit
        scale = max(1.0, abs(area))
        if not (math.isclose(area, msg.area, rel_tol=1e-9, abs_tol=1e-6 * scale) and n == msg.vertex_count
                and all(math.isclose(p, q, abs_tol=1e-6) for p, q in zip(bounds, msg.bounds))):
            raise MessageError("polygon set rejected: area, vertex_count or bounds disagree with the payload")
        return hit

    def _decode(self, data):
        if len(self._members) > self.capacity:
            self._members.clear()
        try:
            payloads = member_payloads(data)
            self._learn([b for b in dict.fromkeys(payloads) if b not in self._members])
        except PolygonSetError as exc:
            raise MessageError(f"polygon set rejected: {exc}") from None
        known = [self._members[b] for b in payloads]
        known = [m for m in known if m is not None]
        if not known:
            none = np.empty(0, dtype=object)
            return none, summary_of(none), np.empty(0, dtype=np.int64) if self.tiling else None
        geoms, areas, counts, bounds, homes = zip(*known)
        bounds = np.array(bounds)
        area = float(np.array(areas).sum())
        box = (float(bounds[:, 0].min()), float(bounds[:, 1].min()), float(bounds[:, 2].max()), float(bounds[:, 3].max()))
        parts = np.empty(len(geoms), dtype=object)
        parts[:] = geoms
        return parts, (area, int(sum(counts)), box), np.array(homes, dtype=np.int64) if self.tiling else None

    def _learn(self, payloads):
        """Decode and validate members never seen before; keep each with its
        summary (area, vertex count, bounds) and home tile. Empty ones map to None."""
        if not payloads:
            return
        try:
            with np.errstate(invalid="ignore"):         # NaN coordinates are rejected below
                geoms = shapely.from_wkb(np.array(payloads, dtype=object))
        except Exception as exc:  # shapely raises GEOSException or ValueError
            raise PolygonSetError(f"undecodable WKB: {exc}") from None
        empty = shapely.is_empty(geoms)
        check_members(geoms[~empty], self.region)
        bounds = shapely.bounds(geoms)
        homes = self.tiling.homes(bounds) if self.tiling else np.full(len(geoms), -1)
        areas, counts = shapely.area(geoms), vertex_counts(geoms)
        for k, b in enumerate(payloads):
            self._members[b] = None if empty[k] else (
                geoms[k], float(areas[k]), int(counts[k]), tuple(bounds[k]), int(homes[k]))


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
def estimate_msg(sender_id, step, estimate, stamp=None, encoder=None):
    """The atomic SharedEstimate; ``encoder`` (a SetEncoder the caller keeps) saves re-encoding pieces."""
    m = SharedEstimate(sender_id=int(sender_id), step=int(step))
    for j, geom in sorted(estimate.targets.items()):
        m.targets.append(TargetEstimate(target_id=int(j), set=polygon_set_msg(geom)))
    m.unexplored_sets = (encoder.messages(estimate.unexplored.pieces) if encoder is not None
                         else [tiled_set_msg(row) for row in estimate.unexplored.pieces])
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
    tiled = [decoder.tiled_members(p) for p in m.unexplored_sets]
    same_tiling = decoder.tiling == tiling
    unexplored = TiledSets.from_members(tiling, [parts for parts, _ in tiled],
                                        homes=[h for _, h in tiled] if same_tiling else None, normalized=True,
                                        max_vertices=max_vertices, tolerance=tolerance)
    return Estimate(targets=targets, unexplored=unexplored)


# --- Fig. 5 metrics ------------------------------------------------------------------
METRIC_FIELDS = {"time": float, "unexplored_area": float, "unexplored_area_per_cone": list,
                 "unexplored_area_low_cones": float, "unexplored_area_high_cones": float,
                 "target_set_area": float, "uncertainty": float, "targets_detected": int,
                 "invariant_violations": int, "unexplored_area_max": float, "certified": bool}


def metrics_msg(rec, stamp=None):
    """MissionMetrics of a per-step record (truth.step_metrics)."""
    m = MissionMetrics(step=int(rec["step"]), **{name: rec[name] for name in METRIC_FIELDS})
    m.header.frame_id = "map"
    if stamp is not None:
        m.header.stamp = stamp
    return m


def metrics_from_msg(m):
    """The per-step record's metric fields of a MissionMetrics (rclpy's or rosbags')."""
    rec = {"step": int(m.step)}
    for name, kind in METRIC_FIELDS.items():
        v = getattr(m, name)
        rec[name] = [float(x) for x in v] if kind is list else kind(v)
    return rec
