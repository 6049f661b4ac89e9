"""A seeded fault model for the world's relay: loss, delay, duplication, reordering.

Every copy the relay would send from a sender to one receiver passes through
that directed link's fault draws:
    - it is lost with probability ``loss``;
    - otherwise it is delivered ``d`` steps later, d uniform in 0..max_delay;
    - with probability ``duplication`` a second copy follows, with its own delay.
With ``reorder`` False a link is first-in first-out: a copy is held back until
the copies submitted before it on that link are delivered. With it True,
copies with different delays overtake each other.

Each (kind, sender, receiver) link has its own RNG, seeded from
(seed, kind, sender, receiver) with numpy's SeedSequence, and takes the same
number of draws per copy whatever the outcome, so one link's faults depend
only on its own traffic, never on other links' or on the order the relay
serves them. With all-zero parameters every copy is delivered at the step it
was submitted, in submission order.
"""
from dataclasses import dataclass
import hashlib
import heapq
import math

import numpy as np

from .parameters import in_range


@dataclass(frozen=True)
class LinkFaultParams:
    loss: float = 0.0           # probability that a copy is dropped, in [0, 1)
    max_delay: int = 0          # steps; each delivered copy waits uniformly 0..max_delay steps
    duplication: float = 0.0    # probability that a delivered copy is delivered a second time, in [0, 1)
    reorder: bool = True        # False: each link is FIFO (copies never overtake); only matters if max_delay > 0
    seed: int = 0               # the faults' seed (the scenario's seed is a fine choice)

    def validate(self):
        return in_range(self, "link.")

    @property
    def faultless(self):
        return self.loss == 0 and self.max_delay == 0 and self.duplication == 0


def _kind_code(kind):
    """A stable 64-bit integer for a kind name (Python's hash() is salted per process)."""
    return int.from_bytes(hashlib.sha256(str(kind).encode("utf-8")).digest()[:8], "big")


class FaultyLinks:
    """The relay's links. ``submit`` what the relay would send, ``due`` what it sends now.

    ``counts`` tallies copies: submitted, lost, duplicated, delivered.
    """

    def __init__(self, params=LinkFaultParams()):
        self.params = params.validate()
        self._rngs = {}             # (kind, sender, receiver) -> Generator
        self._fifo = {}             # (kind, sender, receiver) -> last delivery step
        self._queue = []            # heap of (delivery step, sequence number, receiver, sender, item)
        self._seq = 0
        self.counts = {"submitted": 0, "lost": 0, "duplicated": 0, "delivered": 0}

    def _rng(self, link):
        rng = self._rngs.get(link)
        if rng is None:
            kind, sender, receiver = link
            ss = np.random.SeedSequence([self.params.seed, _kind_code(kind), sender, receiver])
            rng = self._rngs[link] = np.random.default_rng(ss)
        return rng

    def submit(self, step, sender, receivers, item, kind=""):
        """Queue ``item`` from ``sender`` to each of ``receivers`` (ints >= 0), sent at ``step``;
        returns the receivers no copy reaches at ``step`` (lost, or every copy delayed)."""
        receivers = list(receivers)
        for name, v in [("step", step), ("sender", sender)] + [("receiver", r) for r in receivers]:
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 0:
                raise ValueError(f"link_faults: {name} must be an integer >= 0, got {v!r}")
        return [int(r) for r in receivers if not self._submit_one(int(step), int(sender), int(r), item, kind)]

    def _submit_one(self, step, sender, receiver, item, kind):
        """Queue one copy; True if one reaches the receiver at ``step``."""
        p = self.params
        self.counts["submitted"] += 1
        link = (kind, sender, receiver)
        if p.faultless:
            self._push(step, receiver, sender, item)
            return True
        u_loss, u_delay, u_dup, u_dup_delay = self._rng(link).random(4)   # 4 draws per copy, always
        if u_loss < p.loss:
            self.counts["lost"] += 1
            return False
        delays = [self._delay(u_delay)]
        if u_dup < p.duplication:
            self.counts["duplicated"] += 1
            delays.append(self._delay(u_dup_delay))
        on_time = False
        for d in delays:
            when = step + d
            if not p.reorder:
                when = max(when, self._fifo.get(link, when))
                self._fifo[link] = when
            self._push(when, receiver, sender, item)
            on_time |= when == step
        return on_time

    def _delay(self, u):
        return min(self.params.max_delay, math.floor(u * (self.params.max_delay + 1)))

    def _push(self, when, receiver, sender, item):
        heapq.heappush(self._queue, (when, self._seq, receiver, sender, item))
        self._seq += 1

    def due(self, step):
        """[(receiver, sender, item)] to deliver at ``step``: every queued copy due by then,
        oldest delivery step first, then in submission order."""
        out = []
        while self._queue and self._queue[0][0] <= step:
            _, _, receiver, sender, item = heapq.heappop(self._queue)
            out.append((receiver, sender, item))
        self.counts["delivered"] += len(out)
        return out

    def pending(self):
        """Number of copies queued but not yet delivered."""
        return len(self._queue)
