"""The UAV model, ROS-free: what the world and every agent must agree on, the
seeker (eqs. 1-3), the dynamics (eq. 28) and the estimator's X_T, noise bound
[w] (eq. 5) and storage. The world loads it without the estimator or the
planners (``UavModel``); an agent holds it inside its AgentParams.
``uav_model`` flattens either for the MissionState, ``model_mismatch``
compares an agent's with the world's.
"""
from dataclasses import dataclass, field

from uav_search_agent.model.area import area_problem
from uav_search_agent.model.dynamics import DynamicsParams
from uav_search_agent.model.seeker import SeekerParams
from uav_search_agent.parameters import in_range
from uav_search_agent.params_io import flatten


@dataclass(frozen=True)
class EstimatorParams:
    region: tuple = (0.0, 0.0, 300.0, 300.0)   # the bounding box of X_T: (x0, y0, x1, y1), m
    search_area: str = ""                      # X_T as WKT (local ENU frame, m); "" = the region box (model/area.py)
    noise_bound: tuple = (5.0, 5.0)            # [w_i] = [-w1, w1] x [-w2, w2], m
    tile_size: float = 50.0                    # m, storage tiling of the Xbar_l (exact)
    max_vertices: int = 250                    # per piece, before outer simplification
    simplify_tolerance: float = 0.25           # m; a simplification grows a piece by <= 5x this (mitre corners)
    byzantine_tolerance: int = 0               # f: UAVs that may lie with their own keys (estimation/corroboration.py)

    def validate(self):
        in_range(self, "estimator.")
        if len(self.region) != 4 or not (self.region[0] < self.region[2] and self.region[1] < self.region[3]):
            raise ValueError(f"estimator.region must be (x0, y0, x1, y1) with x0 < x1, y0 < y1, got {self.region!r}")
        if len(self.noise_bound) != 2:
            raise ValueError(f"estimator.noise_bound must be two numbers [w1, w2], got {self.noise_bound!r}")
        problem = self.search_area and area_problem(self.search_area, self.region)
        if problem:
            raise ValueError(f"estimator.search_area {problem}")
        return self


@dataclass(frozen=True)
class UavModel:
    seeker: SeekerParams = field(default_factory=SeekerParams)
    dynamics: DynamicsParams = field(default_factory=DynamicsParams)
    estimator: EstimatorParams = field(default_factory=EstimatorParams)

    def validate(self):
        self.seeker.validate()
        self.dynamics.validate()
        self.estimator.validate()
        return self


def uav_model(params):
    """{dotted name: value} of the UAV model (seeker, dynamics, estimator) of a UavModel
    or an AgentParams: what the world publishes in its MissionState."""
    return {f"{group}.{name}": v for group in ("seeker", "dynamics", "estimator")
            for name, v in flatten(getattr(params, group)).items()}


def model_mismatch(mine, theirs):
    """Lines naming every parameter of the UAV model on which two sides disagree."""
    out = []
    for name in sorted(set(mine) | set(theirs)):
        a, b = mine.get(name), theirs.get(name)
        if _norm(a) != _norm(b):
            out.append(f"{name}: this node {a!r}, the world {b!r}")
    return out


def _norm(v):
    if isinstance(v, (list, tuple)):
        return tuple(_norm(x) for x in v)
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else v
