"""The world's relay, ROS-free: who gets a copy of what a UAV sends (eq. 6:
its neighbours in range at the current step), through the links' fault model.
A record (a UAV's own clears, estimator.byzantine_tolerance >= 1) goes to every
UAV of its author's connected component at that step: the UAVs' radios forward
it unchanged, multi-hop; each (author, receiver) pair is one faulty link.

``send`` queues a copy per receiver on the (faulty) links and returns what is
due now; ``due`` what earlier steps delayed to this one. Items are
(kind, payload) pairs, the payload the serialized bytes, forwarded unchanged.

In lockstep the relay is the simulator of the radio and knows what it dropped
or delayed: with ``tells`` it keeps, per receiver, the senders whose estimate or
plan of the current step will not reach it this step, and ``notices`` hands out
each receiver's list once it grew (docs/messages.md, RelayNotice), so that the
receiver stops waiting for them. A real radio does not know: in realtime the
world tells nothing. A missing estimate is only less information: soundness is
unchanged.
"""
from typing import NamedTuple

from .link_faults import FaultyLinks

TOLD = ("estimate", "plan")         # the kinds a receiver's step waits for


class Notice(NamedTuple):
    """To ``receiver``: of ``step``, the estimates of ``estimates`` and the plans of
    ``plans`` (sender ids, ascending) will not come this step. Cumulative over the step."""
    receiver: int
    step: int
    estimates: tuple
    plans: tuple


def receivers(links, i):
    """UAV i's neighbours in the links [(a, b, distance)] of a step."""
    return [b if a == i else a for a, b, _ in links if i in (a, b)]


def component(links, i):
    """The UAVs connected to UAV i (multi-hop) over the links [(a, b, distance)] of a step, i left out."""
    adjacent = {}
    for a, b, _ in links:
        adjacent.setdefault(a, []).append(b)
        adjacent.setdefault(b, []).append(a)
    return connected(adjacent, i)


def connected(adjacent, i):
    """The UAVs connected to UAV i (multi-hop) in the graph {uav: neighbours}, i left out, ascending."""
    seen, todo = {i}, [i]
    while todo:
        for n in adjacent.get(todo.pop(), ()):
            if n not in seen:
                seen.add(n)
                todo.append(n)
    return sorted(seen - {i})


FORWARDED = ("record",)       # the kinds the UAVs' radios forward to the author's whole component


def addressees(kind, links, i):
    """Who gets UAV i's ``kind``: its neighbours, or for a forwarded kind its component."""
    return component(links, i) if kind in FORWARDED else receivers(links, i)


class Relay:
    def __init__(self, fault_params, tells=False):
        self.links = FaultyLinks(fault_params)
        self.tells = tells
        self._step, self._absent, self._grown = None, {}, set()   # receiver -> {kind: senders}, of _step

    def send(self, step, kind, sender, payload, links, of_step=None):
        """[(receiver, (kind, payload))] to hand over now, after queueing sender's copies.
        ``of_step``: the message's own step (a late one is relayed too, and told of never)."""
        missed = self.links.submit(step, sender, addressees(kind, links, sender), (kind, payload), kind)
        if self.tells and missed and kind in TOLD and of_step in (None, step):
            self._note(step, kind, sender, missed)
        return self.due(step)

    def due(self, step):
        return [(r, item) for r, _, item in self.links.due(step)]

    def _note(self, step, kind, sender, missed):
        if step != self._step:
            self._step, self._absent, self._grown = step, {}, set()
        for r in missed:
            self._absent.setdefault(r, {k: set() for k in TOLD})[kind].add(sender)
            self._grown.add(r)

    def notices(self):
        """[Notice] of every receiver whose list grew since the last call."""
        out = [Notice(r, self._step, *(tuple(sorted(self._absent[r][k])) for k in TOLD)) for r in sorted(self._grown)]
        self._grown = set()
        return out

    @property
    def counts(self):
        return dict(self.links.counts)
