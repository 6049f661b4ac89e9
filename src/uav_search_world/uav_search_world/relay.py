"""The world's relay, ROS-free: who gets a copy of what a UAV sends (eq. 6:
its neighbours in range at the current step), through the links' fault model.
A record (a UAV's own clears, estimator.byzantine_tolerance >= 1) goes to every
UAV of its author's connected component at that step: the UAVs' radios forward
it unchanged, multi-hop; each (author, receiver) pair is one faulty link.

``send`` queues a copy per receiver on the (faulty) links and returns what is
due now; ``due`` what earlier steps delayed to this one. Items are
(kind, payload) pairs, the payload the serialized bytes, forwarded unchanged.
"""
from .link_faults import FaultyLinks


def receivers(links, i):
    """UAV i's neighbours in the links [(a, b, distance)] of a step."""
    return [b if a == i else a for a, b, _ in links if i in (a, b)]


def component(links, i):
    """The UAVs connected to UAV i (multi-hop) over the links [(a, b, distance)] of a step, i left out."""
    adjacent = {}
    for a, b, _ in links:
        adjacent.setdefault(a, []).append(b)
        adjacent.setdefault(b, []).append(a)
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
    def __init__(self, fault_params):
        self.links = FaultyLinks(fault_params)

    def send(self, step, kind, sender, payload, links):
        """[(receiver, (kind, payload))] to hand over now, after queueing sender's copies."""
        self.links.submit(step, sender, addressees(kind, links, sender), (kind, payload), kind)
        return self.due(step)

    def due(self, step):
        return [(r, item) for r, _, item in self.links.due(step)]

    @property
    def counts(self):
        return dict(self.links.counts)
