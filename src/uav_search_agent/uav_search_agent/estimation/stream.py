"""One UAV's estimate stream as a receiver hears it, ROS-free: the decoder, a
mirror per sender and the tiling, built from the estimator's parameters and
the message bounds. The agents, the world's metrics, ``watch`` and the
recording reader all read estimates through an EstimateStream.

``decode`` reads a SharedEstimate-shaped record (rclpy's message or rosbags':
only its fields are read) into an EstimateDelta, or raises MessageError: never
a partial one. ``apply`` applies a delta to the sender's mirror
(estimate_delta: a mirror holding the sender's state at a step >= the base
rebuilds the sender's exact state; over a gap only the pieces sent, with whole
tiles elsewhere, a superset of the sender's estimate, so fusion stays sound).
Sets are checked against the region box (wire.check_members), not clipped to a
search area X_T: fusion intersects them with the receiver's own sets, which lie
in X_T, so their part outside it never enters (docs/model.md, "The region X_T").
"""
import numpy as np

from uav_search_agent.estimation.estimate_delta import DIGEST_BYTES, EstimateDelta, PieceDigests
from uav_search_agent.estimation.estimator import Estimate, EstimatorParams
from uav_search_agent.model.polygons import EMPTY
from uav_search_agent.model.tiles import TiledSets, Tiling
from uav_search_agent.params_io import build
from uav_search_agent.protocol.message_bounds import (MessageBounds, check_base_step, check_digest,
                                                      check_piece_index, check_target_ids)
from uav_search_agent.protocol.wire import MessageError, SetDecoder, bounded


class EstimateStream:
    """Mirrors, one per sender: (step, pieces) of the sender's state at that
    step, or absent (never heard, or a gap since)."""

    def __init__(self, estimator, cone_count, bounds=MessageBounds(), tiling=None, digests=None):
        """estimator: EstimatorParams (region, tile size, vertex cap, tolerance);
        ``tiling``: the receiver's own, if it has one (equal to the parameters')."""
        self.tiling = tiling or Tiling(estimator.region, estimator.tile_size)
        self.cone_count, self.bounds = cone_count, bounds
        self.max_vertices, self.tolerance = estimator.max_vertices, estimator.simplify_tolerance
        self.decoder = SetDecoder(estimator.region, self.tiling, bounds)
        self.digests = digests or PieceDigests()
        self.mirrors = {}
        self.gaps = 0                   # deltas that could not be applied (fused partially)

    def receive(self, sender, msg):
        """(Estimate, complete) of a SharedEstimate: decode, then apply."""
        return self.apply(sender, self.decode(msg))

    # --- decoding ------------------------------------------------------------------
    def decode(self, m):
        """The EstimateDelta of a whole SharedEstimate (full or delta), or MessageError."""
        targets = self._targets(m)
        if len(m.unexplored_sets) != self.cone_count:
            raise MessageError(f"estimate rejected: {len(m.unexplored_sets)} unexplored sets, "
                               f"expected {self.cone_count}")
        digest = bounded(check_digest, bytes(m.state_digest), DIGEST_BYTES)
        step, shape = int(m.step), (self.cone_count, len(self.tiling))
        if m.full:
            if m.base_step != step or len(m.pieces):
                raise MessageError("estimate rejected: a full estimate with a base step or a piece list")
            tiled = [self.decoder.tiled_members(p) for p in m.unexplored_sets]
            unexplored = TiledSets.from_members(self.tiling, [parts for parts, _ in tiled],
                                                homes=[h for _, h in tiled], normalized=True)
            return EstimateDelta(step, targets, None, np.arange(unexplored.pieces.size),
                                 unexplored.pieces.ravel().copy(), digest, shape)
        base = bounded(check_base_step, m.base_step, step)
        index = bounded(check_piece_index, list(m.pieces), shape[0] * shape[1])
        return EstimateDelta(step, targets, base, index, self._delta_pieces(m, index), digest, shape)

    def _delta_pieces(self, m, index):
        """The pieces at the listed flat indices: each member of unexplored_sets[l] must lie
        in one listed tile of cone l, at most one per tile; listed tiles without one are empty."""
        tiles = len(self.tiling)
        pieces = np.full(len(index), EMPTY, dtype=object)
        where = {int(i): k for k, i in enumerate(index)}
        for l, p in enumerate(m.unexplored_sets):
            parts, homes = self.decoder.tiled_members(p)
            for g, t in zip(parts, homes):
                k = where.get(l * tiles + int(t)) if t >= 0 else None
                if k is None:
                    raise MessageError(f"estimate rejected: a piece of cone {l + 1} outside the tiles listed for it")
                if pieces[k] is not EMPTY:
                    raise MessageError(f"estimate rejected: two pieces of cone {l + 1} in tile {int(t)}")
                pieces[k] = g
        return pieces

    def _targets(self, m):
        bounded(check_target_ids, [t.target_id for t in m.targets], self.bounds)
        targets = {}
        for t in m.targets:
            geom = self.decoder.geometry(t.set)
            if geom.is_empty:
                raise MessageError(f"estimate rejected: target {t.target_id} has an empty set")
            targets[int(t.target_id)] = geom
        return targets

    # --- the mirrors ------------------------------------------------------------------
    def apply(self, sender, delta):
        """(Estimate to fuse, complete): the sender's whole state at delta.step if
        the mirror covers the base, else the pieces sent with whole tiles elsewhere."""
        mirror = self.mirrors.get(sender)
        if mirror is not None and delta.step <= mirror[0]:
            return self._partial(delta), False           # late or repeated: its own pieces are still valid
        if delta.full:
            pieces = np.empty((self.cone_count, len(self.tiling)), dtype=object)
            pieces.flat[:] = delta.pieces
        elif mirror is not None and mirror[0] >= delta.base:
            pieces = mirror[1].copy()
            pieces.flat[delta.index] = delta.pieces
        else:
            return self._gap(sender, delta)
        if self.digests.state(pieces) != delta.digest:
            return self._gap(sender, delta)
        self.mirrors[sender] = (delta.step, pieces)
        return self._estimate(delta.targets, pieces.copy()), True

    def _gap(self, sender, delta):
        self.mirrors.pop(sender, None)
        self.gaps += 1
        return self._partial(delta), False

    def _partial(self, delta):
        pieces = np.tile(self.tiling.boxes, (self.cone_count, 1))
        pieces.flat[delta.index] = delta.pieces
        return self._estimate(delta.targets, pieces)

    def _estimate(self, targets, pieces):
        return Estimate(targets=dict(targets), unexplored=TiledSets(self.tiling, pieces, self.max_vertices,
                                                                    self.tolerance))

    def complete(self, sender, step):
        """Does this stream hold the sender's whole state at ``step``?"""
        mirror = self.mirrors.get(sender)
        return mirror is not None and mirror[0] == step


def estimator_of_model(uav_model):
    """The EstimatorParams of a UAV model {dotted name: value} (parameters.uav_model:
    what the world's MissionState carries and a recording keeps); raises ValueError."""
    if not isinstance(uav_model, dict):
        raise ValueError("the UAV model is not a {name: value} object")
    return build(EstimatorParams(), {k: v for k, v in uav_model.items() if k.startswith("estimator.")}, "estimator.")
