"""Evidence against a liar (issue 18, item 3), ROS-free.

An honest UAV i names another UAV a when what a signed contradicts what i
knows first hand; it counts the accusations per UAV (``accused``) and tells
each new one in one line. Naming is evidence, never a condition of the
guarantee: the robust estimator (f = estimator.byzantine_tolerance) holds
whether or not a liar is named.

- Cleared over a detection. i's own-only target set X_{i,j} holds target j
  (own measurements only). An author a whose record (its own clears,
  grow-only) leaves no point of X_{i,j} in any Ybar_{a,l} and does not list j
  claims it looked at x_j from every cone and saw nothing. Every target
  satisfies (10) for at least one cone l (the model's assumption; the world
  draws targets so), and an honest a with x_j in F_{a,l} for that cone would
  have detected j and listed it: a lied. One cone is not enough: a target
  hidden from part of cone l can be seen by i through l and missed by an
  honest a through l (measured: an honest UAV named by that rule on seed 1).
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


def cleared_everywhere(target_set, unexplored):
    """Does every Ybar_l (TiledSets) leave no point of ``target_set``? (closed: touching is not cleared)"""
    tiles = unexplored.tiling.overlapping(target_set.bounds)
    return not bool(np.any(shapely.intersects(unexplored.pieces[:, tiles], target_set)))


class Evidence:
    def __init__(self, uav_id, dynamics, tell=None):
        """``dynamics``: the fleet's DynamicsParams; ``tell(line)``: where a new accusation is told."""
        self.uav_id, self.dynamics = uav_id, dynamics
        self.tell = tell or (lambda line: None)
        self.accused = Counter()          # uav -> accusations
        self._plans = {}                  # sender -> (step, start, inputs) of its latest plan
        self._named = set()               # (uav, j) already named for a clear

    def plan(self, sender, step, start, inputs):
        """Check a plan heard from ``sender``; the Accusation, or None."""
        previous = self._plans.get(sender)
        if previous is None or step > previous[0]:
            self._plans[sender] = (step, start, tuple(inputs))
        if previous is None or sender == self.uav_id:
            return None
        why = plan_jump(previous, step, start, self.dynamics)
        return self._accuse(Accusation(sender, step, "plan-jump", why)) if why else None

    def records(self, step, agent):
        """Check ``agent``'s record sets of every author (f >= 1: the intersection of
        what each signed, corroboration.py) against its own detections."""
        if not agent.byzantine_tolerance:
            return []
        own_targets = agent.estimator.own.targets
        authors = {a: (e.targets, e.unexplored) for a, e in agent.estimator.heard.items()}
        return self.clears(step, own_targets, authors)

    def clears(self, step, own_targets, authors):
        """The new accusations of clears over i's own target sets; ``authors``:
        {author: (targets, unexplored)}."""
        out = []
        for a, (targets, unexplored) in sorted(authors.items()):
            for j, xj in sorted(own_targets.items()):
                if a == self.uav_id or j in targets or (a, j) in self._named or not cleared_everywhere(xj, unexplored):
                    continue
                self._named.add((a, j))
                out.append(self._accuse(Accusation(
                    a, step, "cleared-over-detection", f"its record clears every cone over target {j}, which "
                    f"UAV {self.uav_id} detected, and does not list it")))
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
