"""``watch``: a live monitor of a running mission, refreshed in the terminal.

Per UAV: the step of its last shared estimate, the area left per cone
(phi(Xbar_{i,l}), from the PolygonSet summaries of a full estimate, or of the
whole state rebuilt from the deltas: estimation/stream.py), the targets it lists, its
neighbours (communication graph), whether it is certified (phi(Xbar_i) <= 0.1% of
the region, truth.CERTIFY_FRACTION: "yes" when the sum of its per-cone areas is
under that, "no" when one cone's area is over it, "?" between: the union is
not in the summaries) and the invariant violations of that estimate against
the ground truth; under the table, the world's Fig. 5 metrics and certificate.
Parameters: ``fleet`` (UAV ids), ``rate`` (refreshes per second, wall time),
``check_invariant`` (decode every estimate, rebuilding each UAV's whole state with the
estimator parameters of the world's MissionState), ``clear`` (redraw in place with ANSI codes).
With no world heard for NO_WORLD_HINT_S, a line under the table says so and
names the ROS_DOMAIN_ID it listens on (the usual cause: another domain).
"""
import json
import os
import sys
import time
from types import SimpleNamespace

from rclpy.node import Node

from uav_search_agent.params_io import build
from uav_search_agent.estimation.stream import EstimateStream, estimator_of_model
from uav_search_agent.protocol.wire import MessageError
from uav_search_agent.ros.main import help_front, run
from uav_search_agent.ros.params import declare_all
from uav_search_agent.ros.qos import latched, monitor
from uav_search_msgs.msg import CommunicationGraph, GroundTruth, MissionMetrics, MissionState, SharedEstimate
from uav_search_world.truth import CERTIFY_FRACTION, invariant_violations

from .parameters import WATCH_DOCS, WatchParams

QOS = monitor(10)
NO_WORLD_HINT_S = 5.0       # s of wall time without any world message before the hint


RED, RESET = "\x1b[31m", "\x1b[0m"


def no_world_hint(silent_s, domain):
    """The line shown while no world has been heard for ``silent_s`` s, else None."""
    if silent_s < NO_WORLD_HINT_S:
        return None
    return (f"no world heard for {silent_s:.0f} s on ROS_DOMAIN_ID={domain or 0}: is the mission running, "
            f"on this domain? (set ROS_DOMAIN_ID to the launcher's)")


def render(rows, metrics=None, colour=False):
    """The table as text: one row per UAV (dicts from WatchNode.rows). A row whose
    estimate violates the guarantee is marked VIOLATED (red with ``colour``):
    that mission has failed."""
    lines = [f"{'UAV':>3} {'step':>5}  {'area left per cone (m^2)':<56} {'targets':<22} {'nbrs':<8} cert. viol."]
    for r in rows:
        cones = " ".join(f"{a / 1000:5.1f}k" for a in r["area_per_cone"]) if r["area_per_cone"] else "-"
        viol = "-" if r["violations"] is None else str(r["violations"])
        line = (f"{r['uav']:>3} {r['step'] if r['step'] is not None else '-':>5}  {cones:<56} "
                f"{','.join(map(str, r['targets'])) or '-':<22} {','.join(map(str, r['neighbours'])) or '-':<8} "
                f"{r.get('certified', '?'):<5} {viol}")
        if r["violations"]:
            line = f"{RED}{line}  VIOLATED{RESET}" if colour else f"{line}  VIOLATED"
        lines.append(line)
    if metrics is not None:
        lines.append(f"world step {metrics.step} (t = {metrics.time:g} s): phi(Xbar) {metrics.unexplored_area:.0f} m^2, "
                     f"phi(X) {metrics.target_set_area:.0f} m^2, {metrics.targets_detected} targets detected, "
                     f"{metrics.invariant_violations} invariant violations; max over UAVs of phi(Xbar_i) "
                     f"{metrics.unexplored_area_max:.0f} m^2, certified: {'yes' if metrics.certified else 'no'}")
    return "\n".join(lines)


class WatchNode(Node):
    done, exit_code = False, 0          # runs until stopped (ros.main.run)

    def __init__(self, **kwargs):
        super().__init__("watch", **kwargs)
        self.p = p = build(WatchParams(), declare_all(self, WatchParams(), WATCH_DOCS))
        self.fleet = list(p.fleet)
        self.latest, self.neighbours, self.truth, self.metrics = {}, {}, None, None
        self.estimator = self.stream = None     # the mission's EstimatorParams, once its MissionState is heard
        self.whole = {}                 # UAV -> its whole Estimate at its latest step, or None (a gap)
        self.early = []                 # (UAV, estimate) heard before the mission state
        self.started, self.world_heard = time.monotonic(), False
        for i in self.fleet:
            self.create_subscription(SharedEstimate, f"/uav{i}/outbox/estimate",
                                     lambda m, i=i: self.on_estimate(i, m), QOS)
        for cls, topic, cb, qos in ((CommunicationGraph, "/world/communication_graph", self.on_graph, QOS),
                                    (GroundTruth, "/world/ground_truth", self.on_truth, QOS),
                                    (MissionState, "/world/mission", self.on_mission, latched()),
                                    (MissionMetrics, "/world/metrics", self.on_metrics, QOS)):
            self.create_subscription(cls, topic, lambda m, cb=cb: self.on_world(cb, m), qos)
        self.timer = self.create_timer(1.0 / p.rate, self.refresh)

    def on_world(self, callback, m):
        self.world_heard = True
        callback(m)

    def on_metrics(self, m):
        self.metrics = m

    def on_graph(self, g):
        nb = {i: [] for i in g.uav_ids}
        for a, b in zip(g.edge_a, g.edge_b):
            nb.setdefault(a, []).append(b)
            nb.setdefault(b, []).append(a)
        self.neighbours = {i: sorted(v) for i, v in nb.items()}

    def on_mission(self, m):
        if self.estimator is not None:
            return
        try:
            self.estimator = estimator_of_model(json.loads(m.uav_model))
        except ValueError as exc:
            return self.get_logger().warning(f"mission state without a usable UAV model: {exc}")
        early, self.early = self.early, []
        for uav, msg in early:              # estimates heard before the estimator parameters were known
            self.on_estimate(uav, msg)

    def on_truth(self, m):
        self.truth = [SimpleNamespace(target_id=int(t.target_id), x=t.position.x, y=t.position.y,
                                      detectable_cones=list(t.detectable_cones)) for t in m.targets]

    def on_estimate(self, uav, m):
        """Keep UAV ``uav``'s latest message and, checking the invariant, its whole state
        (the message applied to this monitor's mirror of that UAV)."""
        self.latest[uav] = m
        if not self.p.check_invariant:
            return
        if self.estimator is None:
            self.early = self.early[-100:] + [(uav, m)]
            return
        self.stream = self.stream or EstimateStream(self.estimator, len(m.unexplored_sets))
        try:
            est, complete = self.stream.receive(uav, m)
        except MessageError as exc:
            self.get_logger().warning(f"UAV {uav}: estimate not decodable: {exc}")
            self.whole[uav] = None
            return
        self.whole[uav] = est if complete else None

    def violations(self, uav):
        """Invariant violations of UAV ``uav``'s whole latest estimate, None if unknown."""
        est = self.whole.get(uav)
        if not self.p.check_invariant or self.truth is None or est is None:
            return None
        return len(invariant_violations(uav, est, self.truth))

    def areas(self, uav, m):
        """phi(Xbar_{i,l}) per cone: from a full message's summaries or the whole state, else unknown."""
        if m.full:
            return [float(s.area) for s in m.unexplored_sets]
        est = self.whole.get(uav)
        return [float(a) for a in est.unexplored.areas()] if est is not None else []

    def certified(self, areas):
        """"yes", "no" or "?" from the per-cone areas (see the module docstring)."""
        if self.estimator is None or not areas:
            return "?"
        x0, y0, x1, y1 = self.estimator.region
        limit = CERTIFY_FRACTION * (x1 - x0) * (y1 - y0)
        return "yes" if sum(areas) <= limit else "no" if max(areas) > limit else "?"

    def rows(self):
        out = []
        for i in self.fleet:
            m = self.latest.get(i)
            out.append({"uav": i, "step": int(m.step) if m else None,
                        "area_per_cone": self.areas(i, m) if m else [],
                        "targets": sorted(int(t.target_id) for t in m.targets) if m else [],
                        "neighbours": self.neighbours.get(i, []),
                        "certified": self.certified(self.areas(i, m)) if m else "?",
                        "violations": self.violations(i) if m else None})
        return out

    def refresh(self):
        text = render(self.rows(), self.metrics, colour=self.p.clear)
        hint = None if self.world_heard else no_world_hint(time.monotonic() - self.started,
                                                           os.environ.get("ROS_DOMAIN_ID"))
        text += f"\n{hint}" if hint else ""
        sys.stdout.write(("\x1b[H\x1b[2J" if self.p.clear else "") + text + "\n")
        sys.stdout.flush()


def main(args=None):
    help_front("watch", __doc__, WatchParams(), WATCH_DOCS, args)
    return run(WatchNode, "uav_search_tools", args=args)


if __name__ == "__main__":
    sys.exit(main())
