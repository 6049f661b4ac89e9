"""Seeded scenarios with the paper's distributions (Sec. VI, DESIGN.md).

Every number is a field of ScenarioParams. A Scenario saves to and loads from
YAML. The generator reports how many draws it rejected and why.
"""
from dataclasses import asdict, dataclass, field
import math

import numpy as np
import shapely
import shapely.prepared
import yaml

from uav_search_agent.model.area import area_geometry, area_problem
from uav_search_agent.model.dynamics import UavState
from uav_search_agent.model.seeker import ConeGeometry, SeekerParams, reach

from .visibility import detectable_cones
from .parameters import in_range


@dataclass(frozen=True)
class ScenarioParams:
    region: tuple = (0.0, 0.0, 300.0, 300.0)       # the bounding box of X_T, m
    search_area: str = ""                           # X_T as WKT in region (model/area.py); "" = the box
    altitude: float = 100.0                         # UAV flight altitude, m
    obstacle_count: int = 7
    obstacle_side: tuple = (40.0, 60.0)             # footprint sides, uniform, m
    obstacle_height: tuple = (80.0, 90.0)           # uniform, m
    obstacle_spacing: float = 20.0                  # minimal distance between boxes, m
    target_count: int = 10
    target_max_obstacle_distance: float = 15.0      # m, so that many are partially hidden
    uav_count: int = 4
    uav_start_region: tuple = (0.0, 0.0, 300.0, 300.0)
    max_draws: int = 100000

    def validate(self):
        """The ranges (parameters.py), then what they cannot say. The region, the
        search area and the altitude are the UAV model's (parameters.on_uav_model), not parameters."""
        in_range(self, "scenario.")
        for name in ("region", "uav_start_region"):
            x0, y0, x1, y1 = getattr(self, name)
            if not (x0 < x1 and y0 < y1):
                raise ValueError(f"scenario.{name} must have x0 < x1 and y0 < y1")
        problem = self.search_area and area_problem(self.search_area, self.region)
        if problem:
            raise ValueError(f"scenario.search_area {problem}")
        if self.search_area and not self.area().intersects(shapely.box(*self.uav_start_region)):
            raise ValueError("scenario.uav_start_region does not meet the search area")
        if not (self.altitude > 0 and math.isfinite(self.altitude)):
            raise ValueError("scenario.altitude must be > 0")
        for name in ("obstacle_side", "obstacle_height"):
            lo, hi = getattr(self, name)
            if not lo <= hi:
                raise ValueError(f"scenario.{name} must be (lo, hi) with lo <= hi")
        return self

    def area(self):
        """X_T: the search area, or the region box."""
        return area_geometry(self.search_area, self.region)


@dataclass
class Target:
    target_id: int
    x: float
    y: float
    detectable_cones: list      # per cone: assumption (10) holds there


@dataclass
class Scenario:
    seed: int
    params: ScenarioParams
    obstacles: np.ndarray                      # (k, 5): min_x, min_y, max_x, max_y, height
    targets: list
    uavs: list                                 # [(uav_id, UavState)]
    rejections: dict = field(default_factory=dict)

    def to_dict(self):
        return {
            "seed": self.seed,
            "params": {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self.params).items()},
            "obstacles": [[float(v) for v in row] for row in self.obstacles],
            "targets": [{"id": t.target_id, "x": t.x, "y": t.y,
                         "detectable_cones": [bool(b) for b in t.detectable_cones]} for t in self.targets],
            "uavs": [{"id": i, "x": s.x, "y": s.y, "z": s.z, "heading": s.heading} for i, s in self.uavs],
            "rejections": dict(self.rejections),
        }

    def save(self, path):
        with open(path, "w") as f:
            yaml.safe_dump(self.to_dict(), f, sort_keys=False)

    @classmethod
    def from_dict(cls, d):
        p = ScenarioParams(**{k: tuple(v) if isinstance(v, list) else v for k, v in d["params"].items()})
        p.validate()
        obstacles = np.array(d["obstacles"], dtype=float).reshape(-1, 5)
        targets = [Target(int(t["id"]), float(t["x"]), float(t["y"]), list(t["detectable_cones"]))
                   for t in d["targets"]]
        uavs = [(int(u["id"]), UavState(float(u["x"]), float(u["y"]), float(u["z"]), heading=float(u["heading"])))
                for u in d["uavs"]]
        return cls(int(d["seed"]), p, obstacles, targets, uavs, dict(d.get("rejections", {})))

    @classmethod
    def load(cls, path):
        with open(path) as f:
            return cls.from_dict(yaml.safe_load(f))


def _outside(area, pt, rejections, reason):
    """Is ``pt`` not strictly inside the search area (None: the region box, always inside)?"""
    if area is None or area.contains(pt):
        return False
    rejections[reason] = rejections.get(reason, 0) + 1
    return True


def _draw_obstacles(rng, p, rejections, area):
    x0, y0, x1, y1 = p.region
    boxes, polys = [], []
    draws = 0
    while len(boxes) < p.obstacle_count:
        draws += 1
        if draws > p.max_draws:
            raise RuntimeError(f"could not place {p.obstacle_count} obstacles in {p.max_draws} draws")
        w, d = rng.uniform(*p.obstacle_side, size=2)
        cx, cy = rng.uniform(x0, x1), rng.uniform(y0, y1)
        h = rng.uniform(*p.obstacle_height)
        poly = shapely.box(cx - w / 2, cy - d / 2, cx + w / 2, cy + d / 2)
        if _outside(area, shapely.Point(cx, cy), rejections, "obstacle_centre_outside_area"):
            continue
        if any(poly.distance(q) < p.obstacle_spacing for q in polys):
            rejections["obstacle_too_close"] = rejections.get("obstacle_too_close", 0) + 1
            continue
        polys.append(poly)
        boxes.append([*poly.bounds, h])
    return np.array(boxes, dtype=float).reshape(-1, 5), polys


def _draw_targets(rng, p, boxes, polys, rejections, geometry, view_reach, area):
    x0, y0, x1, y1 = p.region
    union = shapely.union_all(polys) if polys else None
    targets, draws = [], 0
    while len(targets) < p.target_count:
        draws += 1
        if draws > p.max_draws:
            raise RuntimeError(f"could not place {p.target_count} targets in {p.max_draws} draws")
        pt = shapely.Point(rng.uniform(x0, x1), rng.uniform(y0, y1))
        if _outside(area, pt, rejections, "target_outside_area"):
            continue
        if union is not None and union.covers(pt):
            rejections["target_inside_obstacle"] = rejections.get("target_inside_obstacle", 0) + 1
            continue
        if union is not None and union.distance(pt) > p.target_max_obstacle_distance:
            rejections["target_far_from_obstacles"] = rejections.get("target_far_from_obstacles", 0) + 1
            continue
        ok = detectable_cones((pt.x, pt.y), boxes, geometry, p.altitude, view_reach)
        if not any(ok):
            rejections["target_violates_assumption_10"] = rejections.get("target_violates_assumption_10", 0) + 1
            continue
        targets.append(Target(len(targets) + 1, pt.x, pt.y, ok))
    return targets


def generate(seed, params=ScenarioParams(), seeker=SeekerParams(), cones=None):
    """A scenario drawn from ``numpy.random.default_rng(seed)``. With a search area,
    obstacle centres, targets and UAV starts are drawn strictly inside it
    (uniform in the box, the others rejected); obstacles may reach past it."""
    p = params.validate()
    rng = np.random.default_rng(seed)
    rejections = {}
    geometry = ConeGeometry(cones)
    area = shapely.prepared.prep(p.area()) if p.search_area else None
    boxes, polys = _draw_obstacles(rng, p, rejections, area)
    targets = _draw_targets(rng, p, boxes, polys, rejections, geometry, reach(seeker, p.altitude), area)
    uavs = [(i + 1, _draw_start(rng, p, rejections, area)) for i in range(p.uav_count)]
    return Scenario(seed, p, boxes, targets, uavs, rejections)


def _draw_start(rng, p, rejections, area):
    sx0, sy0, sx1, sy1 = p.uav_start_region
    for _ in range(p.max_draws):
        x, y = float(rng.uniform(sx0, sx1)), float(rng.uniform(sy0, sy1))
        if not _outside(area, shapely.Point(x, y), rejections, "uav_start_outside_area"):
            return UavState(x, y, p.altitude, heading=float(rng.uniform(-math.pi, math.pi)))
    raise RuntimeError(f"could not place a UAV start in the search area in {p.max_draws} draws")
