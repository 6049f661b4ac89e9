"""What the world measures of the distributed system, ROS-free: when each event
of a step happened, the sizes of the estimates it relayed, and how long the
relay held a message (from its callback to the copies handed to DDS).
``figures`` gives them as the summary's medians and percentiles.
"""
import time

from uav_search_agent.percentiles import figures_ms, median as _median


class MissionStats:
    def __init__(self, clock=time.monotonic):
        self.clock = clock
        self.phases, self.phase, self.t_step = [], {}, None
        self.estimate_bytes, self.plan_bytes = [], []     # serialized sizes of what the relay carried
        self.record_bytes = []                            # records: only with estimator.byzantine_tolerance >= 1
        self.relay_hold = {}               # kind -> [ms from the callback to the copies handed to DDS]

    def step_began(self):
        if self.t_step is not None:
            self.phases.append(self.phase)
        self.phase, self.t_step = {}, self.clock()

    def mark(self, name):
        """Wall time since the step's observations left, for the step-timing figures."""
        if self.t_step is not None:
            self.phase.setdefault(name, self.clock() - self.t_step)

    def relayed(self, kind, t_received):
        """One message relayed: the time it was held, from ``t_received`` (the
        clock at its callback: signature and bounds checked) to now (its copies
        for every receiver in range handed to DDS)."""
        self.relay_hold.setdefault(kind, []).append(1e3 * (self.clock() - t_received))

    def figures(self, simulated_time, uav_count):
        out = {"step_timing_ms_median": self._phase_medians(),
               "estimate_bytes": _sizes(self.estimate_bytes, simulated_time, uav_count),
               "plan_bytes": _sizes(self.plan_bytes, simulated_time, uav_count), "relay_hold_ms": {}}
        if self.record_bytes:
            out["record_bytes"] = _sizes(self.record_bytes, simulated_time, uav_count)
        for kind, held in sorted(self.relay_hold.items()):
            out["relay_hold_ms"][kind] = figures_ms(held)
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
