"""The world's relay, ROS-free: who gets a copy of what a UAV sends (eq. 6:
its neighbours in range at the current step), through the links' fault model.

``send`` queues a copy per receiver on the (faulty) links and returns what is
due now; ``due`` what earlier steps delayed to this one. Items are
(kind, payload) pairs, the payload the serialized bytes, forwarded unchanged.
"""
from .link_faults import FaultyLinks


def receivers(links, i):
    """UAV i's neighbours in the links [(a, b, distance)] of a step."""
    return [b if a == i else a for a, b, _ in links if i in (a, b)]


class Relay:
    def __init__(self, fault_params):
        self.links = FaultyLinks(fault_params)

    def send(self, step, kind, sender, payload, links):
        """[(receiver, (kind, payload))] to hand over now, after queueing sender's copies."""
        self.links.submit(step, sender, receivers(links, sender), (kind, payload), kind)
        return self.due(step)

    def due(self, step):
        return [(r, item) for r, _, item in self.links.due(step)]

    @property
    def counts(self):
        return dict(self.links.counts)
