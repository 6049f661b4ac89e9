"""Evidence against a liar (issue 18, item 3), ROS-free.

An honest UAV i names another UAV a when what a signed contradicts what i
knows first hand; it counts the accusations per UAV (``accused``) and tells
each new one in one line. Naming is evidence, never a condition of the
guarantee: the robust estimator (f = estimator.byzantine_tolerance) holds
whether or not a liar is named.

- Cleared over a detection. i's own-only target set X_{i,j} holds target j
  (own measurements only). Where i saw j through cone l (X_{i,j} met only
  F_{i,l} of its footprint when it was measured), an author a whose record
  (its own clears, grow-only) leaves no point of X_{i,j} in Ybar_{a,l} and
  does not list j claims it looked at j from cone l and saw nothing. An
  honest a would then have detected j, unless (10) fails for cone l at x_j
  although i's viewpoint in C_l saw it: with partly hidden targets that is
  possible, so this is evidence, not proof.
- A plan that jumps. A plan's start state is the sender's state x_k. Its
  earlier plan (step k0 < k, start s0, inputs u) puts it at f(s0, u_0) at
  k0 + 1 (eq. 28); every period moves it at most V T (constant speed). So
  |x_k - f(s0, u_0)| <= V T (k - k0 - 1) + slack, the slack covering a first
  input the world did not apply (a late control): heading off by at most
  2 u_max T^2, so at most V T 2 u_max T^2 in position. An older plan (k < k0)
  is held to |x_k - s0| <= V T (k0 - k). Both are exact consequences of the
  dynamics, so an honest sender is never named for them.
"""
from collections import Counter
from dataclasses import dataclass
import math

import numpy as np
import shapely

from uav_search_agent.model.dynamics import step as dynamics_step
from uav_search_agent.model.polygons import AREA_TOLERANCE

POSITION_TOLERANCE = 0.01        # m: float rounding of a state through a message


@dataclass(frozen=True)
class Accusation:
    uav: int
    step: int
    kind: str          # "cleared-over-detection" or "plan-jump"
    detail: str

    def line(self, accuser):
        return f"evidence: UAV {self.uav} lied ({self.kind}, step {self.step}): {self.detail} (seen by UAV {accuser})"


def plan_jump(previous, step, start, dynamics):
    """Why a plan of ``step`` starting at ``start`` cannot follow the sender's
    ``previous`` plan (step k0, start s0, inputs), or None (see the module)."""
    k0, s0, inputs = previous
    vt = dynamics.speed * dynamics.period
    if step > k0 and len(inputs):
        anchor, allowed = dynamics_step(s0, inputs[0], dynamics), vt * (step - k0 - 1)
        allowed += vt * 2 * dynamics.input_bound * dynamics.period ** 2
    else:
        anchor, allowed = s0, vt * abs(step - k0)
    off = math.dist(start.position, anchor.position)
    if off > allowed + POSITION_TOLERANCE:
        return f"plan of step {step} starts {off:.1f} m from where its plan of step {k0} allows ({allowed:.1f} m)"
    return None


def seen_from(target_set, cone_fovs):
    """The cone l through which a target in ``target_set`` was seen, if only one
    F_{i,l} meets it (with positive area), else None."""
    met = np.flatnonzero(shapely.area(shapely.intersection(cone_fovs, target_set)) > AREA_TOLERANCE)
    return int(met[0]) if len(met) == 1 else None


def cleared_over(target_set, unexplored, l):
    """Does Ybar_l (TiledSets) leave no point of ``target_set``? (closed: touching is not cleared)"""
    tiles = unexplored.tiling.overlapping(target_set.bounds)
    return not bool(np.any(shapely.intersects(unexplored.pieces[l, tiles], target_set)))


class Evidence:
    def __init__(self, uav_id, dynamics, tell=None):
        """``dynamics``: the fleet's DynamicsParams; ``tell(line)``: where a new accusation is told."""
        self.uav_id, self.dynamics = uav_id, dynamics
        self.tell = tell or (lambda line: None)
        self.accused = Counter()          # uav -> accusations
        self.cones_seen = {}              # target j -> cones i saw it through
        self._plans = {}                  # sender -> (step, start, inputs) of its latest plan
        self._named = set()               # (uav, j, l) already named for a clear

    def plan(self, sender, step, start, inputs):
        """Check a plan heard from ``sender``; the Accusation, or None."""
        previous = self._plans.get(sender)
        if previous is None or step > previous[0]:
            self._plans[sender] = (step, start, tuple(inputs))
        if previous is None or sender == self.uav_id:
            return None
        why = plan_jump(previous, step, start, self.dynamics)
        return self._accuse(Accusation(sender, step, "plan-jump", why)) if why else None

    def observe(self, cone_fovs, own_targets, detections):
        """After i's own update: the cone each detected target was seen through."""
        for j in detections:
            l = seen_from(own_targets[j], cone_fovs)
            if l is not None:
                self.cones_seen.setdefault(j, set()).add(l)

    def records(self, step, own_targets, authors):
        """Check every author's record sets ({author: (targets, unexplored)}, each
        the intersection of what it signed) against i's own detections."""
        out = []
        for a, (targets, unexplored) in sorted(authors.items()):
            for j, cones in sorted(self.cones_seen.items()):
                if a == self.uav_id or j in targets or j not in own_targets:
                    continue
                for l in sorted(cones):
                    if (a, j, l) not in self._named and cleared_over(own_targets[j], unexplored, l):
                        self._named.add((a, j, l))
                        out.append(self._accuse(Accusation(
                            a, step, "cleared-over-detection",
                            f"its record clears cone {l + 1} over target {j}, which UAV {self.uav_id} saw "
                            f"from cone {l + 1}, and does not list it")))
        return out

    def summary(self):
        """{uav id (str): accusations}, for the stats."""
        return {str(i): n for i, n in sorted(self.accused.items())}

    def _accuse(self, accusation):
        self.accused[accusation.uav] += 1
        self.tell(accusation.line(self.uav_id))
        return accusation


def gather(accused_maps):
    """The sum of several ``Evidence.summary()`` maps (the fleet's accusations)."""
    out = Counter()
    for m in accused_maps:
        out.update({str(i): int(n) for i, n in (m or {}).items()})
    return dict(sorted(out.items(), key=lambda item: int(item[0])))
