"""Parameter files: every default is written down and agrees with the dataclasses;
bad values are refused with the parameter's name."""
import os

import pytest
import yaml

from uav_search_agent.agent import AgentParams
from uav_search_agent.params_io import build, flatten
from uav_search_world.scenario import ScenarioParams
from uav_search_world.world import WorldParams

ROOT = os.path.join(os.path.dirname(__file__), "..", "src")


def flat_yaml(path, node):
    with open(path) as f:
        params = yaml.safe_load(f)[node]["ros__parameters"]
    out = {}

    def walk(d, prefix):
        for k, v in d.items():
            if isinstance(v, dict):
                walk(v, prefix + k + ".")
            else:
                out[prefix + k] = v
    walk(params, "")
    return out


def test_agent_yaml_has_every_default():
    got = flat_yaml(os.path.join(ROOT, "uav_search_agent", "config", "agent.yaml"), "/**")
    want = flatten(AgentParams())
    want.update({"uav_id": 1, "fleet": [1, 2, 3, 4], "wait_timeout": 5.0, "extra_subscribers": 0})
    assert got == want


def test_world_yaml_has_every_default():
    got = flat_yaml(os.path.join(ROOT, "uav_search_world", "config", "world.yaml"), "world")
    want = {f"scenario.{k}": v for k, v in flatten(ScenarioParams()).items()}
    want.update({f"world.{k}": v for k, v in flatten(WorldParams()).items()})
    want.update({k: v for k, v in flatten(AgentParams()).items() if k.split(".")[0] in ("seeker", "dynamics", "estimator")})
    want.update({"seed": 1, "scenario_file": "", "duration": 600.0, "mode": "lockstep", "control_timeout": 5.0,
                 "start_timeout": 60.0, "output_dir": "", "publish_truth": True,
                 "extra_subscribers": 0})
    assert got == want


@pytest.mark.parametrize("yaml_file, node", [("record.yaml", "recorder"), ("watch.yaml", "watch")])
def test_tool_node_yaml_has_every_declared_default(ros_context, tmp_path, yaml_file, node):
    from rclpy.parameter import Parameter
    from uav_search_tools.recorder_node import RecorderNode
    from uav_search_tools.watch_node import WatchNode
    got = flat_yaml(os.path.join(ROOT, "uav_search_tools", "config", yaml_file), node)
    if node == "recorder":
        n = RecorderNode(context=ros_context, parameter_overrides=[Parameter("output", value=str(tmp_path / "bag"))])
        got["output"] = str(tmp_path / "bag")
    else:
        n = WatchNode(context=ros_context)
    try:
        builtin = {"use_sim_time", "start_type_description_service"}       # every rclpy node has these
        declared = {name: p.value for name, p in n.get_parameters_by_prefix("").items() if name not in builtin}
        assert declared == got
    finally:
        n.destroy_node()


@pytest.mark.parametrize("name, value, message", [
    ("mpc.alpha1", float("nan"), "mpc.alpha1"),
    ("dynamics.period", -0.5, "dynamics.period"),
    ("mpc.horizon", 0, "mpc.horizon"),
    ("estimator.noise_bound", [5.0], "estimator.noise_bound"),
    ("planner", "random", "planner"),
    ("mpc.cell", "2.5", "mpc.cell"),
    ("no.such", 1, "unknown parameter"),
    ("lawnmower.turn_radius", 0.0, "lawnmower.turn_radius"),
    ("lawnmower.margin", -1.0, "lawnmower.margin"),
    ("cover.cell", 0.5, "cover.cell"),
    ("cover.plan_steps", 65, "cover.plan_steps"),
    ("cover.claim_plans", 1, "cover.claim_plans"),
])
def test_bad_values_are_refused_by_name(name, value, message):
    with pytest.raises(ValueError, match=message.replace(".", r"\.")):
        build(AgentParams(), {name: value})


def test_overrides_apply():
    p = build(AgentParams(), {"mpc.horizon": 3, "mpc.input_levels": [-1.0, 1.0], "dynamics.speed": 20.0})
    assert p.mpc.horizon == 3 and p.mpc.input_levels == ((-1.0, 1.0),) * 3 and p.dynamics.speed == 20.0
