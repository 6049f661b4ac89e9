"""Delta estimates, ROS-free: a UAV shares only the pieces of its Xbar_{i,l}
that changed since its receivers last heard from it (docs/model.md, "Delta
estimates").

The unexplored sets are TiledSets (tiles.py): pieces[l, t] = Xbar_{i,l} cap
tile_t, immutable and in normal form, so "unchanged" is exact. At step k a
sender shares an EstimateDelta: its whole target list L_i with every X_{i,j}
(small, and it keeps the estimate atomic), the pieces (l, t) that changed
after a base step b, and a digest of its whole Xbar_i at k. A receiver whose
mirror of the sender holds the sender's state at a step v >= b rebuilds the
sender's exact state at k (every piece not sent is unchanged since b) and
fuses it as a full estimate (eqs. 19-20): the same sets, bit for bit. Over a
gap (loss, a restart, a digest that disagrees) it fuses only the pieces sent,
the other tiles taken whole: each piece is Xbar_{i,l} cap tile_t of the
sender's valid estimate at k, so this is a superset of that estimate and the
fusion stays sound; the mirror is repaired by the next full estimate.

Choice of b (DeltaSender.share): the oldest of the last steps at which each
current neighbour was in range (it then received the sender's state), or a
full estimate when a neighbour was never in range, or that step is more
than ``full_every`` steps back; and a full one every ``full_every`` steps.
"""
from dataclasses import dataclass
import hashlib

import numpy as np
import shapely

from uav_search_agent.parameters import in_range
from uav_search_agent.protocol import wire

DIGEST_BYTES = 16


@dataclass(frozen=True)
class SharingParams:
    full_every: int = 20        # steps: a full estimate at least this often (1: always full, as before deltas)

    def validate(self):
        return in_range(self, "sharing.")


@dataclass
class EstimateDelta:
    """What a UAV shares at ``step``: L_i with each X_{i,j}, the pieces at the flat
    indices ``index`` (l * T + t, increasing) of its Xbar_i, and the digest of the
    whole Xbar_i (``shape`` = (L, T)). ``base`` None: a full estimate (every piece); otherwise every
    piece not sent is unchanged since step ``base``."""

    step: int
    targets: dict
    base: object
    index: np.ndarray
    pieces: np.ndarray
    digest: bytes
    shape: tuple                # (L, T): cones and tiles of the sender's TiledSets

    @property
    def full(self):
        return self.base is None


class PieceDigests:
    """blake2b of each piece's ISO WKB (2-D, little endian: the bytes on the wire),
    remembered by identity (pieces are immutable and kept alive while remembered,
    so an id is never reused under an entry; at most ``capacity``, then the
    memory starts afresh); the state digest is the
    blake2b of the per-piece digests in (l, t) order. An empty piece digests as
    no bytes (it is not sent)."""

    def __init__(self, capacity=20000):
        self.capacity = capacity
        self._digest, self._size, self._alive = {}, {}, {}      # by id: digest, WKB bytes, the piece itself

    def wkb_bytes(self, pieces):
        """Bytes of the ISO WKB of ``pieces`` (each digested before by ``state``)."""
        return sum(map(self._size.__getitem__, map(id, pieces)))

    def state(self, pieces):
        flat = pieces.ravel()
        if len(self._digest) > self.capacity:
            self._digest, self._size, self._alive = {}, {}, {}
        ids = list(map(id, flat))
        missing = set(ids).difference(self._digest)
        if missing:
            new = {i: g for i, g in zip(ids, flat) if i in missing}
            geoms = np.array(list(new.values()), dtype=object)
            wkbs = wire.encode_each(geoms)
            wkbs[shapely.is_empty(geoms)] = b""        # every empty set is one set, whatever its type
            for (i, g), b in zip(new.items(), wkbs):
                self._digest[i] = hashlib.blake2b(b, digest_size=DIGEST_BYTES).digest()
                self._size[i], self._alive[i] = len(b), g
        return hashlib.blake2b(b"".join(map(self._digest.__getitem__, ids)), digest_size=DIGEST_BYTES).digest()


def full_delta(step, estimate, digests=None):
    """The full EstimateDelta of a whole Estimate (every piece)."""
    pieces = estimate.unexplored.pieces
    return EstimateDelta(step=int(step), targets=dict(estimate.targets), base=None, index=np.arange(pieces.size),
                         pieces=pieces.ravel().copy(), digest=(digests or PieceDigests()).state(pieces),
                         shape=pieces.shape)


class DeltaSender:
    """One UAV's side: what changed, since when, and which base its neighbours hold."""

    def __init__(self, params=SharingParams(), digests=None):
        self.params = params.validate()
        self.digests = digests or PieceDigests()
        self._last = None               # the pieces shared at the previous step
        self._changed_at = None         # (L, T): the last step at which each piece changed
        self._first = None              # this life's first step (a restart starts a new life)
        self._heard = {}                # neighbour -> last step it was in range
        self.last_bytes = 0             # WKB bytes of the sets of the last delta shared

    def share(self, step, estimate, neighbours):
        """The EstimateDelta of ``estimate`` (the state after this step's
        observation) for the UAVs in range at ``step``."""
        pieces = estimate.unexplored.pieces
        self._track(step, estimate.unexplored)
        base = self.base(step, neighbours)
        for n in neighbours:
            self._heard[n] = step
        if base is None:
            index = np.arange(pieces.size)
        else:
            index = np.flatnonzero(self._changed_at.ravel() > base)
        delta = EstimateDelta(step=int(step), targets=dict(estimate.targets), base=base, index=index,
                              pieces=pieces.ravel()[index], digest=self.digests.state(pieces), shape=pieces.shape)
        self.last_bytes = self.digests.wkb_bytes(delta.pieces) + wire.wkb_bytes(delta.targets.values())
        return delta

    @property
    def last_shared(self):
        """The (L, T) pieces of the state shared at the last step (None before any)."""
        return self._last

    def base(self, step, neighbours):
        """b, or None for a full estimate (module docstring)."""
        every = self.params.full_every
        if every == 1 or (step - self._first) % every == 0:
            return None
        heard = [self._heard.get(n) for n in neighbours]
        if any(h is None for h in heard):
            return None
        base = min(heard, default=step - 1)
        return None if step - base > every else base

    def _track(self, step, unexplored):
        """Mark the pieces that differ from the last step's (a new object that is
        equal bit for bit is unchanged). The last pieces are kept alive, so an
        equal id is the same object."""
        pieces, ids = unexplored.pieces, unexplored.piece_ids()
        if self._last is None or self._last.shape != pieces.shape:
            self._first, self._changed_at = step, np.full(pieces.shape, step, dtype=np.int64)
        else:
            moved = ids != self._last_ids
            moved[moved] = ~shapely.equals_exact(pieces[moved], self._last[moved], 0.0)
            self._changed_at[moved] = step
        self._last, self._last_ids = pieces.copy(), ids
