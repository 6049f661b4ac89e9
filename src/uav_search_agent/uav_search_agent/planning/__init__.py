"""Planning: the Planner interface (planner.py) and the one factory of the planners.

mpc.py is the paper's SM-MPC; lawnmower.py the survey baseline; cover.py the
certifying planner. They share the raster of the unexplored sets (raster.py),
the survey lanes (lanes.py) and the route tracker (tracker.py, dubins.py).
"""
from uav_search_agent.model.area import search_area
from uav_search_agent.planning.cover import CoverPlanner
from uav_search_agent.planning.lawnmower import LawnmowerPlanner
from uav_search_agent.planning.mpc import SmMpcPlanner

PLANNERS = ("mpc", "lawnmower", "cover")


def make_planner(name, params, geometry, unexplored, index=0, count=1, library=None, fleet=None):
    """The planner ``name`` (one of PLANNERS) of UAV ``index`` of a fleet of
    ``count`` (``fleet``: the sorted UAV ids, default 0..count-1): params is the
    AgentParams (seeker, dynamics and the planners' groups), geometry the
    ConeGeometry, unexplored the estimator's tiled sets, library the
    raster.TemplateLibrary it shares with other planners (or none)."""
    if name == "mpc":
        return SmMpcPlanner(geometry.cones, params.seeker, params.dynamics, unexplored, params.mpc, library)
    if name == "lawnmower":
        return LawnmowerPlanner(unexplored.tiling.region, index, count, params.dynamics, geometry, params.seeker,
                                params.tracking)
    if name == "cover":
        return CoverPlanner(geometry.cones, params.seeker, params.dynamics, unexplored, geometry, params.cover,
                            params.tracking, index, count, library, fleet,
                            search_area(params.estimator) if params.estimator.search_area else None,
                            params.estimator.byzantine_tolerance)
    raise ValueError(f"planner must be one of {PLANNERS}, got {name!r}")
