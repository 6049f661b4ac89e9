"""Parameters: the one parameter file writes down exactly what every node
declares (read from the nodes, not copied here); every parameter has a
descriptor (description, range, read-only) whose range is exactly what
validate() accepts; bad values are refused by name, run-time changes with a
reason, a parameter file with a key written twice with its file and line;
the values that must agree are derived from one parameter."""
from dataclasses import fields, replace
import math
import os

import pytest

from uav_search_agent.agent import AgentParams
from uav_search_agent.parameters import AGENT_DOCS, AgentNodeParams
from uav_search_agent.params_io import build, flatten, read_params_file
from uav_search_agent.protocol.message_bounds import MessageBounds
from uav_search_tools.parameters import RECORDER_DOCS, WATCH_DOCS, RecorderParams, WatchParams
from uav_search_world.link_faults import LinkFaultParams
from uav_search_world.parameters import DOCS as WORLD_DOCS, WorldNodeParams
from uav_search_world.scenario import ScenarioParams
from uav_search_world.world import WorldParams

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
            doc = ALL_DOCS[n]
            if isinstance(value, float):
                r, = d.floating_point_range
                assert (r.from_value, r.to_value) == (doc.lo, doc.hi), n
            elif isinstance(value, int) and not isinstance(value, bool):
                r, = d.integer_range
                assert (r.from_value, r.to_value) == (doc.lo, doc.hi), n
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


def test_the_world_searches_the_uav_models_region_at_its_altitude(ros_context, tmp_path, keystore):
    """scenario.region, scenario.altitude and bounds.altitude are not parameters: the UAV model's."""
    node = make_node("world", ros_context, tmp_path, [("estimator.region", [0.0, 0.0, 200.0, 300.0]),
                                                      ("dynamics.altitude", 120.0)], keystore)
    try:
        assert node.scenario.params.region == (0.0, 0.0, 200.0, 300.0) and node.scenario.params.altitude == 120.0
        assert node.bounds.altitude == 120.0 and {s.z for _, s in node.scenario.uavs} == {120.0}
        assert not {"scenario.region", "scenario.altitude", "bounds.altitude"} & set(declared(node))
    finally:
        node.destroy_node()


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


# Every group of parameters a node declares: (its defaults, the docs that describe it, its prefix).
GROUPS = [(AgentNodeParams(keystore="keys"), AGENT_DOCS, ""), (AgentParams(), AGENT_DOCS, ""),
          (MessageBounds(), AGENT_DOCS, "bounds."), (WorldNodeParams(keystore="keys"), WORLD_DOCS, ""),
          (ScenarioParams(), WORLD_DOCS, "scenario."), (WorldParams(), WORLD_DOCS, "world."),
          (LinkFaultParams(), WORLD_DOCS, "link."), (RecorderParams(), RECORDER_DOCS, ""),
          (WatchParams(), WATCH_DOCS, "")]
ALL_DOCS = {**RECORDER_DOCS, **WATCH_DOCS, **WORLD_DOCS, **AGENT_DOCS}
RANGED = [(g, name) for g, (default, docs, prefix) in enumerate(GROUPS) for name in flatten(default)
          if docs[prefix + name].lo is not None]
# the cross-field checks: the values a range end needs of another parameter
PARTNERS = {"uav_id": lambda v: {"fleet": [v]}, "mpc.horizon": lambda v: {"mpc.input_levels": [-1.0, 0.0, 1.0]}}


def test_the_groups_are_every_parameter_the_nodes_declare():
    """mission.yaml writes down what the nodes declare (test above): GROUPS cover exactly that."""
    names = {prefix + n for default, docs, prefix in GROUPS for n in flatten(default)
             if not docs[prefix + n].derived}
    assert names == set(flat_yaml(["/**"]))


def _accepts(g, name, value):
    default, _, prefix = GROUPS[g]
    try:
        build(default, {name: value, **PARTNERS.get(prefix + name, lambda v: {})(value)})
    except ValueError as e:
        assert (prefix + name) in str(e), e          # refused by name
        return False
    return True


def _outside(x, direction):
    return x + direction if isinstance(x, int) else math.nextafter(x, direction * math.inf)


@pytest.mark.parametrize("g, name", RANGED, ids=[GROUPS[g][2] + n for g, n in RANGED])
def test_the_advertised_range_is_exactly_what_validate_accepts(g, name):
    """Both ends accepted, the next value beyond either refused (of a list: its first entry at
    the low end, its last at the high end); the range's type is the parameter's."""
    default, docs, prefix = GROUPS[g]
    doc, value = docs[prefix + name], flatten(default)[name]
    assert isinstance(doc.lo, int) == isinstance(doc.hi, int) == isinstance(value[0] if isinstance(value, list)
                                                                            else value, int)
    for end, direction in ((doc.lo, -1), (doc.hi, 1)):
        def at(x):
            if not isinstance(value, list):
                return x
            return [x, *value[1:]] if direction < 0 else [*value[:-1], x]
        assert _accepts(g, name, at(end)), (name, end)
        assert not _accepts(g, name, at(_outside(end, direction))), (name, _outside(end, direction))


@pytest.mark.parametrize("default, docs, prefix", GROUPS)
def test_validate_checks_the_range_without_build(default, docs, prefix):
    """validate() itself (not only the loader) refuses a value beyond a range."""
    for f in fields(default):
        doc = docs.get(prefix + f.name)
        if doc is not None and doc.lo is not None and not isinstance(getattr(default, f.name), tuple):
            with pytest.raises(ValueError, match=(prefix + f.name).replace(".", r"\.")):
                replace(default, **{f.name: _outside(doc.hi, 1)}).validate()


def test_a_key_written_twice_is_refused_with_its_file_and_line(tmp_path):
    path = tmp_path / "twice.yaml"
    path.write_text("/**:\n  ros__parameters:\n    extra_subscribers: 0\n    mpc: {cell: 2.5}\n"
                    "    extra_subscribers: 1\n")
    with pytest.raises(ValueError, match=f"^{path}:5: duplicate key 'extra_subscribers'$"):
        read_params_file(path)
    path.write_text("/**:\n  ros__parameters:\n    mpc:\n      cell: 2.5\n      cell: 3.0\n")
    with pytest.raises(ValueError, match="twice.yaml:5: duplicate key 'cell'"):
        read_params_file(path)


def _mission_file(tmp_path, **changes):
    """mission.yaml with {dotted name: value} changed."""
    from uav_search_agent.params_io import write_params_file
    path = tmp_path / "mission.yaml"
    write_params_file(path, {**flat_yaml(["/**"]), **changes})
    return str(path)


def test_the_step_count_is_the_loaded_periods(tmp_path):
    """A parameter file with T = 0.25 s gives the launcher (start, mission.launch.py) twice the steps."""
    from uav_search_tools.presets import load_preset
    quick = load_preset("paper", _mission_file(tmp_path, **{"dynamics.period": 0.25}))
    assert load_preset("paper").steps(10.0) == 20 and quick.steps(10.0) == 40


def test_the_scenario_and_bounds_are_the_uav_models(tmp_path):
    """estimator.region and dynamics.altitude are the only sources of the scenario's region and
    altitude and of bounds.altitude, in the in-process runner's presets as in the world."""
    from uav_search_tools.presets import load_preset
    from uav_search_tools.runner import preset_scenario
    p = load_preset("8uav-600m", _mission_file(tmp_path, **{"dynamics.altitude": 120.0}))
    assert p.scenario.region == p.agent.estimator.region == (0.0, 0.0, 600.0, 600.0)
    assert p.scenario.altitude == p.bounds.altitude == 120.0
    assert {s.z for _, s in preset_scenario(p, 1).uavs} == {120.0}


def test_a_scenario_file_of_another_region_is_refused(tmp_path):
    from uav_search_world.parameters import mission_world
    from uav_search_world.scenario import generate
    model = AgentParams()
    generate(1, replace(ScenarioParams(), region=(0.0, 0.0, 200.0, 300.0))).save(str(tmp_path / "s.yaml"))
    with pytest.raises(ValueError, match="region"):
        mission_world(WorldNodeParams(scenario_file=str(tmp_path / "s.yaml"), keystore="k"), ScenarioParams(),
                      WorldParams(), model, MessageBounds())
