"""The planners behind one interface (ROS-free): the factory builds each of
agent.PLANNERS as a Planner, the lawnmower and the cover planner fly with the
one set of tracking parameters, and what a planner keeps is its own."""
from dataclasses import replace
import math

import pytest

from uav_search_agent.agent import PLANNERS, Agent, AgentParams
from uav_search_agent.model.dynamics import UavState
from uav_search_agent.model.seeker import SeekerParams, reach
from uav_search_agent.params_io import flatten
from uav_search_agent.planning import make_planner
from uav_search_agent.planning.planner import Planner
from uav_search_agent.planning.raster import TemplateLibrary
from uav_search_agent.planning.tracker import TrackingParams

START = UavState(150.0, -60.0, heading=math.pi / 2)       # south of the region, flying north into it


def agent_with(name, **groups):
    return Agent(1, replace(AgentParams(), planner=name, **groups), fleet=[1, 2])


@pytest.mark.parametrize("name", PLANNERS)
def test_the_factory_builds_each_planner_as_the_agent_uses_it(name):
    agent = agent_with(name)
    made = make_planner(name, agent.params, agent.geometry, agent.estimator.unexplored, 0, 2)
    assert isinstance(made, Planner) and type(made) is type(agent.planner)
    agent.observe(START, {})
    agent.prepare()
    made.prepare(START)
    inputs = made.plan(START, agent.estimator.unexplored, ())
    assert inputs == agent.plan() and len(inputs) >= 2
    assert all(abs(u) <= agent.params.dynamics.input_bound for u in inputs)


def test_an_unknown_planner_is_refused_by_name():
    agent = agent_with("mpc")
    with pytest.raises(ValueError, match="spiral"):
        make_planner("spiral", agent.params, agent.geometry, agent.estimator.unexplored)
    with pytest.raises(ValueError, match="planner must be one of"):
        AgentParams(planner="spiral").validate()


def test_a_planner_must_plan_and_may_leave_prepare_out():
    class Idle(Planner):
        pass

    class Still(Planner):
        def plan(self, state, unexplored, neighbour_plans=()):
            return (0.0, 0.0)
    with pytest.raises(TypeError):
        Idle()
    still = Still()
    assert still.prepare(START) is None and still.plan(START, None) == (0.0, 0.0)


def test_lawnmower_and_cover_fly_with_the_one_set_of_tracking_parameters():
    names = set(flatten(AgentParams()))
    assert {f"tracking.{n}" for n in ("margin", "turn_radius", "lead_in", "lookahead", "rate_gain")} <= names
    assert not {n for n in names if n.startswith("lawnmower.")}
    assert not names & {f"cover.{n}" for n in ("margin", "turn_radius", "lead_in", "lookahead", "rate_gain")}
    tracking = TrackingParams(lookahead=25.0, rate_gain=1.5)
    for name in ("lawnmower", "cover"):
        agent = agent_with(name, tracking=tracking)
        agent.planner.plan(START, agent.estimator.unexplored)
        follower = agent.planner.follower
        assert agent.planner.tracking is tracking and (follower.lookahead, follower.rate_gain) == (25.0, 1.5)
    with pytest.raises(ValueError, match="tracking.lookahead"):
        replace(AgentParams(), tracking=TrackingParams(lookahead=0.0)).validate()


@pytest.mark.parametrize("name", ["mpc", "cover"])
@pytest.mark.parametrize("altitude", [100.0, 140.0])
def test_the_raster_is_made_at_the_altitude_flown(name, altitude):
    """Its margin is the footprint's reach at the first state's altitude plus 10 m."""
    agent = agent_with(name)
    assert agent.planner.raster is None
    agent.planner.plan(replace(START, z=altitude), agent.estimator.unexplored)
    r = agent.planner.raster
    assert r.margin == math.ceil((reach(SeekerParams(), altitude) + 10.0) / r.cell) + 1


def test_footprint_templates_belong_to_their_planner():
    first, second = agent_with("mpc"), agent_with("mpc")
    first.planner.plan(START, first.estimator.unexplored)
    assert first.planner.templates._cache and not second.planner.templates._cache


@pytest.mark.parametrize("name", ["mpc", "cover"])
def test_agents_given_one_template_library_share_its_templates_and_plan_the_same(name):
    library = TemplateLibrary()
    params = AgentParams(planner=name)
    a, b = (Agent(i, params, fleet=[1, 2], library=library) for i in (1, 2))
    alone = Agent(1, params, fleet=[1, 2])
    assert a.planner.templates is b.planner.templates
    assert alone.planner.templates is not a.planner.templates
    for agent in (a, alone):
        agent.observe(START, {})
    assert list(a.plan()) == list(alone.plan())
    assert library.templates(SeekerParams(depression=1.0), a.geometry.cones, 5.0, 720) is not a.planner.templates
