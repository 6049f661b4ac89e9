"""The world's parts from its parameters, ROS-free. ``load(group)`` takes the
node's ``group(defaults, prefix)``, which declares one parameter group and
returns it validated, and builds what the mission needs from the groups."""
from dataclasses import dataclass

from uav_search_agent.model.dynamics import DynamicsParams
from uav_search_agent.model.seeker import SeekerParams
from uav_search_agent.model.uav_model import EstimatorParams, UavModel
from uav_search_agent.protocol.message_bounds import MessageBounds

from .link_faults import LinkFaultParams
from .parameters import WorldNodeParams, mission_world
from .scenario import ScenarioParams
from .world import WorldParams


@dataclass
class WorldSetup:
    p: WorldNodeParams
    bounds: MessageBounds
    link_faults: LinkFaultParams
    model: UavModel               # shared with the agents, which check it against theirs
    scenario: object              # scenario.Scenario
    world: object                 # world.World


def load(group):
    p, link_faults = group(WorldNodeParams()), group(LinkFaultParams(), "link.")
    scenario_params, world_params = group(ScenarioParams(), "scenario."), group(WorldParams(), "world.")
    model = UavModel(group(SeekerParams(), "seeker."), group(DynamicsParams(), "dynamics."),
                     group(EstimatorParams(), "estimator.")).validate()
    bounds = group(MessageBounds(altitude=model.dynamics.altitude), "bounds.")      # bounds.altitude: derived
    scenario, world = mission_world(p, scenario_params, world_params, model, bounds)
    return WorldSetup(p, bounds, link_faults, model, scenario, world)
