"""The simulated world: dynamics, detections (4)-(5), communication graph (6).

Owns the ground truth. Deterministic: the measurement noise comes from
``numpy.random.default_rng([seed, step, uav_id])``, so it does not depend on
the order in which observations are asked for.
"""
from dataclasses import dataclass

import numpy as np
import shapely

from uav_search_agent.model.dynamics import DynamicsParams, step as dynamics_step
from uav_search_agent.model.seeker import SeekerParams, footprint_corners
from uav_search_agent.model.uav_model import EstimatorParams

from .visibility import line_of_sight
from .parameters import in_range


@dataclass(frozen=True)
class WorldParams:
    """The world's own parameters. The measurement noise bound [w] of eq. (5) is
    part of the UAV model (estimator.noise_bound), written once for world and UAVs."""
    comm_range: float = 200.0             # d^c, m
    comm_blocked_by_obstacles: bool = False

    def validate(self):
        return in_range(self, "world.")


@dataclass
class Observation:
    uav_id: int
    step: int
    state: object                 # UavState
    footprint: np.ndarray         # (4, 2) ground corners of F_i
    detections: dict              # target id -> (y1, y2)


class World:
    def __init__(self, scenario, params=WorldParams(), seeker=SeekerParams(), dynamics=DynamicsParams(),
                 noise_bound=EstimatorParams().noise_bound):
        """noise_bound: [w] = (w1, w2), the measurement noise y = x_t + w, w uniform in [-w, w]."""
        self.scenario, self.params = scenario, params.validate()
        self.noise_bound = tuple(float(w) for w in noise_bound)
        self.seeker, self.dynamics = seeker.validate(), dynamics.validate()
        self.step_index = 0
        self.states = dict(scenario.uavs)
        self.target_ids = np.array([t.target_id for t in scenario.targets], dtype=int)
        self.target_xyz = np.array([[t.x, t.y, 0.0] for t in scenario.targets], dtype=float).reshape(-1, 3)

    @property
    def uav_ids(self):
        return sorted(self.states)

    def observe(self, uav_id):
        """What UAV ``uav_id`` measures at the current step: eqs. (4)-(5)."""
        s = self.states[uav_id]
        corners = footprint_corners(s.x, s.y, s.z, s.heading, self.seeker)
        in_fov = _inside_convex(corners, self.target_xyz[:, :2])
        visible = in_fov.copy()
        if np.any(in_fov):
            visible[in_fov] = line_of_sight(np.array(s.position), self.target_xyz[in_fov], self.scenario.obstacles)
        detections, seen = {}, np.flatnonzero(visible)
        if not len(seen):                 # no noise drawn, so no generator needed
            return Observation(uav_id, self.step_index, s, corners, detections)
        rng = np.random.default_rng([self.scenario.seed, self.step_index, uav_id])
        w1, w2 = self.noise_bound
        for idx in seen:
            noise = rng.uniform([-w1, -w2], [w1, w2])
            detections[int(self.target_ids[idx])] = tuple(float(v) for v in self.target_xyz[idx, :2] + noise)
        return Observation(uav_id, self.step_index, s, corners, detections)

    def links(self):
        """Undirected edges (i, i', distance) of G_k with i < i', eq. (6)."""
        ids, out = self.uav_ids, []
        for a_pos, a in enumerate(ids):
            for b in ids[a_pos + 1:]:
                pa, pb = np.array(self.states[a].position), np.array(self.states[b].position)
                dist = float(np.linalg.norm(pa - pb))
                if self.params.comm_range - dist < 0:
                    continue
                if self.params.comm_blocked_by_obstacles and not line_of_sight(pa, pb, self.scenario.obstacles)[0]:
                    continue
                out.append((a, b, dist))
        return out

    def neighbours(self, links=None):
        """N_{i,k} for every UAV (from ``links`` when already computed)."""
        nb = {i: set() for i in self.uav_ids}
        for a, b, _ in (self.links() if links is None else links):
            nb[a].add(b)
            nb[b].add(a)
        return nb

    def advance(self, inputs, grounded=()):
        """Apply u_{i,k} to every UAV (missing ones keep their previous input) but
        those ``grounded`` (not yet taken off: they stay at their start)."""
        for i, s in self.states.items():
            if i in grounded:
                continue
            u = inputs.get(i, s.yaw_rate_derivative)
            self.states[i] = dynamics_step(s, u, self.dynamics)
        self.step_index += 1


def _inside_convex(corners, pts):
    """Points inside (or on) the counter-clockwise convex polygon ``corners``."""
    a, b = corners, corners[(np.arange(len(corners)) + 1) % len(corners)]
    side = ((b[:, 0] - a[:, 0])[:, None] * (pts[:, 1][None, :] - a[:, 1][:, None])
            - (b[:, 1] - a[:, 1])[:, None] * (pts[:, 0][None, :] - a[:, 0][:, None]))
    return np.all(side >= 0, axis=0)


def footprint_polygon(observation):
    return shapely.Polygon(observation.footprint)
