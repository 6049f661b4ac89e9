"""SM-MPC: the score's raster follows the exact sets, and the planner's choices."""
import math

import numpy as np
import shapely

from uav_search_agent.agent import Agent, AgentParams
from uav_search_agent.dynamics import UavState
from uav_search_agent.mpc import UnexploredRaster
from uav_search_tools.runner import Mission, MissionParams, paper_scenario


def test_incremental_raster_equals_a_fresh_one():
    """After observations and fusions (pieces replaced many times), the raster the
    planner keeps in step equals one built from scratch from the exact sets."""
    m = Mission(paper_scenario(21), MissionParams(duration=60.0, check_invariant=False))
    for _ in range(m.steps):
        m.step()
    for a in m.agents.values():
        kept = a.planner.raster
        kept.sync(a.estimator.unexplored)
        fresh = UnexploredRaster(a.estimator.unexplored, kept.cell, margin=(kept.margin - 1) * kept.cell)
        assert np.array_equal(kept.masks, fresh.masks)
        assert kept.masks.any() and not kept.masks.all()


def test_planner_turns_toward_unexplored_ground():
    """A UAV at the west edge heading north, everything explored but a patch to its
    east: the chosen first input turns it right (negative yaw acceleration)."""
    agent = Agent(1, AgentParams())
    sets = agent.estimator.unexplored
    sets.pieces[:] = shapely.normalize(shapely.intersection(sets.pieces, shapely.box(60, 150, 120, 250)))
    agent.state = UavState(20.0, 150.0, 100.0, heading=math.pi / 2)
    seq = agent.plan()
    assert len(seq) == 2 and seq[0] < 0
