"""Parameters: the one parameter file writes down exactly what every node
declares (read from the nodes, not copied here); every parameter has a
descriptor (description, range, read-only); bad values are refused by name,
and run-time changes are refused with a reason."""
import os

import pytest

from uav_search_agent.agent import AgentParams
from uav_search_agent.params_io import build, read_params_file

ROOT = os.path.join(os.path.dirname(__file__), "..")
MISSION_YAML = os.path.join(ROOT, "src", "uav_search_tools", "config", "mission.yaml")
BUILTIN = {"use_sim_time", "start_type_description_service"}       # every rclpy node has these


def flat_yaml(blocks):
    """The dotted parameters of the given blocks of mission.yaml, later blocks winning."""
    return {k: v for b in blocks for k, v in read_params_file(MISSION_YAML, b).items()}


def make_node(name, ctx, tmp_path, overrides=(), keystore=None):
    from rclpy.parameter import Parameter
    from uav_search_agent.ros.agent_node import AgentNode
    from uav_search_tools.recorder_node import RecorderNode
    from uav_search_tools.watch_node import WatchNode
    from uav_search_world.world_node import WorldNode
    over = [Parameter(k, value=v) for k, v in overrides]
    if keystore and name in ("world", "agent"):
        over.append(Parameter("keystore", value=keystore))
    if name == "recorder":
        over.append(Parameter("output", value=str(tmp_path / "bag")))
    cls = {"world": WorldNode, "agent": AgentNode, "recorder": RecorderNode, "watch": WatchNode}[name]
    return cls(context=ctx, parameter_overrides=over)


def declared(node):
    return {n: p.value for n, p in node.get_parameters_by_prefix("").items() if n not in BUILTIN}


NODES = ["world", "agent", "recorder", "watch"]


def test_mission_yaml_writes_down_every_declared_default(ros_context, tmp_path, keystore):
    """The file's one /** block holds exactly the union of what the nodes declare, at their defaults."""
    written = flat_yaml(["/**"])
    seen = set()
    for name in NODES:
        node = make_node(name, ros_context, tmp_path, keystore=keystore)
        try:
            have = declared(node)
        finally:
            node.destroy_node()
        if name == "recorder":
            have["output"] = written["output"]       # make_node points it into tmp_path
        if "keystore" in have:
            have["keystore"] = written["keystore"]
        assert {n: written.get(n) for n in have} == have, name
        seen |= set(have)
    assert set(written) == seen, f"written but declared by no node: {sorted(set(written) - seen)}"


@pytest.mark.parametrize("name", NODES)
def test_every_parameter_has_a_descriptor_and_is_read_only(ros_context, tmp_path, name, keystore):
    from rclpy.parameter import Parameter
    node = make_node(name, ros_context, tmp_path, keystore=keystore)
    try:
        names = sorted(declared(node))
        docs = open(os.path.join(ROOT, "docs", "parameters.md")).read()
        for d, n in zip(node.describe_parameters(names), names):
            assert d.description and d.read_only, n
            value = node.get_parameter(n).value
            if isinstance(value, float):
                assert len(d.floating_point_range) == 1, n
            elif isinstance(value, int) and not isinstance(value, bool):
                assert len(d.integer_range) == 1, n
            assert f"`{n}`" in docs or f"`{n.split('.')[0]}.*`" in docs, f"{n} is not in docs/parameters.md"
        # what `ros2 param set` does: refused with a reason, the value unchanged
        first = names[0]
        before = node.get_parameter(first).value
        result = node.set_parameters([Parameter(first, value=before)])[0]
        assert not result.successful and "read-only" in result.reason
        assert node.get_parameter(first).value == before
    finally:
        node.destroy_node()


def test_out_of_range_and_mistyped_values_are_refused_at_start(ros_context, tmp_path, keystore):
    from rclpy.exceptions import ParameterException
    with pytest.raises(ParameterException, match="dynamics.period"):
        make_node("agent", ros_context, tmp_path, [("dynamics.period", -0.5)], keystore)
    with pytest.raises(ParameterException, match="wait_timeout"):
        make_node("agent", ros_context, tmp_path, [("wait_timeout", "soon")], keystore)
    with pytest.raises(ValueError, match="mode"):
        make_node("world", ros_context, tmp_path, [("mode", "fast")], keystore)
    with pytest.raises(ValueError, match="keystore is not set"):
        make_node("agent", ros_context, tmp_path)


def test_world_refuses_a_region_that_is_not_the_uav_models(ros_context, tmp_path, keystore):
    with pytest.raises(ValueError, match="estimator.region"):
        make_node("world", ros_context, tmp_path, [("estimator.region", [0.0, 0.0, 200.0, 300.0])], keystore)


@pytest.mark.parametrize("name, value, message", [
    ("mpc.alpha1", float("nan"), "mpc.alpha1"),
    ("dynamics.period", -0.5, "dynamics.period"),
    ("mpc.horizon", 0, "mpc.horizon"),
    ("estimator.noise_bound", [5.0], "estimator.noise_bound"),
    ("planner", "random", "planner"),
    ("mpc.cell", "2.5", "mpc.cell"),
    ("no.such", 1, "unknown parameter"),
    ("tracking.turn_radius", 0.0, "tracking.turn_radius"),
    ("tracking.margin", -1.0, "tracking.margin"),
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


def test_parameters_doc_is_up_to_date():
    from uav_search_tools.parameters_doc import markdown
    with open(os.path.join(ROOT, "docs", "parameters.md")) as f:
        assert f.read() == markdown(), "regenerate it: ./uavs parameters-doc > docs/parameters.md"


def test_a_parameter_file_written_reads_back_the_same(tmp_path):
    from uav_search_agent.params_io import read_params_file, write_params_file
    values = {"fleet": [1, 2, 3], "scenario.region": (0.0, 0.0, 600.0, 600.0), "mpc.alpha1": 0.002, "planner": "mpc",
              "bounds.max_targets": 128, "check_invariant": True}
    write_params_file(tmp_path / "p.yaml", values)
    back = read_params_file(tmp_path / "p.yaml")
    assert back == {**values, "scenario.region": [0.0, 0.0, 600.0, 600.0]}
