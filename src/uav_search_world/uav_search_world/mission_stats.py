"""What the world measures of the distributed system, ROS-free: when each event
of a step happened, the sizes of the estimates it relayed, and the relay's
latency. ``figures`` gives them as the summary's medians and percentiles.
"""
import time

from uav_search_agent.percentiles import median as _median, p99 as _p99


class MissionStats:
    def __init__(self, clock=time.monotonic):
        self.clock = clock
        self.phases, self.phase, self.t_step = [], {}, None
        self.estimate_bytes, self.plan_bytes = [], []     # serialized sizes of what the relay carried
        self.relay_latency = {}            # kind -> [(total ms, first hop ms)]

    def step_began(self):
        if self.t_step is not None:
            self.phases.append(self.phase)
        self.phase, self.t_step = {}, self.clock()

    def mark(self, name):
        """Wall time since the step's observations left, for the step-timing figures."""
        if self.t_step is not None:
            self.phase.setdefault(name, self.clock() - self.t_step)

    def relayed(self, kind, source_ns, received_ns, now_ns):
        """Relay latency from the sender's publish (DDS source timestamp) to the
        copies handed to DDS for every receiver, and the first hop alone."""
        self.relay_latency.setdefault(kind, []).append(((now_ns - source_ns) / 1e6, (received_ns - source_ns) / 1e6))

    def figures(self, simulated_time, uav_count):
        out = {"step_timing_ms_median": self._phase_medians(),
               "estimate_bytes": _sizes(self.estimate_bytes, simulated_time, uav_count),
               "plan_bytes": _sizes(self.plan_bytes, simulated_time, uav_count), "relay_latency_ms": {}}
        for kind, samples in sorted(self.relay_latency.items()):
            total, hop = zip(*samples)
            out["relay_latency_ms"][kind] = {"median": round(_median(total), 3), "p99": round(_p99(total), 3),
                                             "first_hop_median": round(_median(hop), 3)}
        return out

    def _phase_medians(self):
        phases = self.phases + ([self.phase] if self.phase else [])
        names = sorted({n for p in phases for n in p})
        return {n: round(1e3 * _median([p[n] for p in phases if n in p]), 2) for n in names}


def _sizes(sizes, simulated_time, uav_count):
    """Median and largest message, and bytes per UAV per simulated second ({} for none)."""
    if not sizes:
        return {}
    return {"median": _median(sizes), "max": max(sizes),
            "per_uav_per_second": round(sum(sizes) / max(1, uav_count) / max(1e-9, simulated_time), 1)}
