"""Scenario presets: the paper's scenario and bigger fleets on bigger regions.

A preset is a ROS 2 parameter file, config/presets/<name>.yaml, holding only
the overrides of config/mission.yaml (scenario.*, estimator.region and
estimator.search_area, which are the scenario's region X_T, fleet and the bounds
a bigger mission breaks); a ROS user loads it after mission.yaml
(``--params-file mission.yaml --params-file presets/<name>.yaml``). The
launcher passes both files to every node; ``load_preset`` reads the same two
files into the dataclasses for the in-process runner, so that both run the
same mission. Each file's comments give its densities and what it scales.
"""
from dataclasses import dataclass
import os

from uav_search_agent.agent import AgentParams
from uav_search_agent.protocol.message_bounds import MessageBounds
from uav_search_agent.params_io import build, flatten, read_params_file
from uav_search_world.parameters import on_uav_model
from uav_search_world.scenario import ScenarioParams
from uav_search_world.world import WorldParams

PRESETS = ("paper", "8uav-600m", "16uav-1km", "l-shape", "hole")
DEFAULT = "paper"


def config_dir():
    """The installed config/ folder of uav_search_tools (mission.yaml, presets/)."""
    from ament_index_python.packages import get_package_share_directory
    return os.path.join(get_package_share_directory("uav_search_tools"), "config")


def mission_file():
    return os.path.join(config_dir(), "mission.yaml")


def preset_file(name):
    """The parameter file of preset ``name`` (one of PRESETS)."""
    if name not in PRESETS:
        raise ValueError(f"unknown preset {name!r}: choose from {', '.join(PRESETS)}")
    return os.path.join(config_dir(), "presets", f"{name}.yaml")


@dataclass(frozen=True)
class Preset:
    """A preset's overrides and the parameters they make (mission.yaml + the preset)."""
    name: str
    file: str
    overrides: dict
    scenario: ScenarioParams
    agent: AgentParams
    world: WorldParams
    bounds: MessageBounds
    fleet: tuple

    @property
    def uav_count(self):
        return self.scenario.uav_count

    def steps(self, duration):
        """The steps of a mission of ``duration`` s at this preset's period T (dynamics.period)."""
        return int(round(duration / self.agent.dynamics.period))


def _group(values, prefix):
    return {k[len(prefix):]: v for k, v in values.items() if k.startswith(prefix)}


def load_preset(name=DEFAULT, base_file=None):
    """Preset ``name`` on top of ``base_file`` (default: the installed mission.yaml),
    checked: every name is one the nodes declare (mission.yaml writes them all),
    the fleet is 1..uav_count and the bounds hold the scenario's targets. The
    scenario searches the UAV model's region at its altitude (on_uav_model)."""
    path = preset_file(name)
    base, overrides = read_params_file(base_file or mission_file()), read_params_file(path)
    unknown = sorted(set(overrides) - set(base))
    if unknown:
        raise ValueError(f"{base_file or mission_file()} lacks parameter(s) that preset {name} sets: "
                         f"{', '.join(unknown)}; a parameter file holds every parameter (copy config/mission.yaml)")
    values = {**base, **overrides}
    agent_names = flatten(AgentParams())
    agent = build(AgentParams(), {k: v for k, v in values.items() if k in agent_names})
    preset = Preset(name, path, overrides,
                    scenario=on_uav_model(build(ScenarioParams(), _group(values, "scenario.")), agent),
                    agent=agent,
                    world=build(WorldParams(), _group(values, "world.")),
                    bounds=build(MessageBounds(altitude=agent.dynamics.altitude), _group(values, "bounds.")),
                    fleet=tuple(values["fleet"]))
    return _checked(preset)


def _checked(p):
    if p.fleet != tuple(range(1, p.uav_count + 1)):
        raise ValueError(f"preset {p.name}: fleet must be 1..{p.uav_count}, got {list(p.fleet)}")
    if p.bounds.max_targets < p.scenario.target_count or p.bounds.max_target_id < p.scenario.target_count:
        raise ValueError(f"preset {p.name}: bounds.max_targets/max_target_id below {p.scenario.target_count} targets")
    return p


def add_preset_argument(parser):
    parser.add_argument("--preset", choices=PRESETS, default=DEFAULT,
                        help=f"scenario preset (config/presets/<name>.yaml; default {DEFAULT})")
