"""Scenario presets (config/presets/<name>.yaml): each loads on top of mission.yaml,
holds obstacles and targets at the paper's densities, generates valid scenarios,
is read by the nodes as by the in-process runner, and runs without violations;
a preset's multi-process mission gives the in-process runner's metrics."""
import json
import os
import subprocess

import numpy as np
import pytest
import shapely

from uav_search_tools.presets import PRESETS, load_preset

from test_launcher import KEYS, read_jsonl
from test_ros_run import resolve

PAPER_AREA = 300.0 * 300.0          # the paper's 7 obstacles and 10 targets on 90,000 m^2
ALLOWED = ("scenario.", "estimator.region", "estimator.search_area", "bounds.", "fleet", "wait_timeout",
           "control_timeout", "start_timeout", "world_silence_timeout")


def _area(region):
    return (region[2] - region[0]) * (region[3] - region[1])


@pytest.mark.parametrize("name", PRESETS)
def test_preset_is_installed_and_overrides_only_the_scenario_and_its_bounds(name):
    p = load_preset(name)
    assert os.path.isfile(p.file) and p.file.endswith(os.path.join("config", "presets", f"{name}.yaml"))
    assert p.overrides and all(k.startswith(ALLOWED) for k in p.overrides), p.overrides
    assert p.agent.estimator.region == p.scenario.region == p.scenario.uav_start_region
    assert p.fleet == tuple(range(1, p.uav_count + 1))
    assert p.bounds.max_targets >= p.scenario.target_count


@pytest.mark.parametrize("name, uavs, side", [("paper", 4, 300.0), ("8uav-600m", 8, 600.0),
                                              ("16uav-1km", 16, 1000.0)])
def test_preset_keeps_the_papers_densities_and_uav_model(name, uavs, side):
    p, paper = load_preset(name), load_preset("paper")
    assert p.uav_count == uavs and p.scenario.region == (0.0, 0.0, side, side)
    scale = _area(p.scenario.region) / PAPER_AREA
    assert p.scenario.obstacle_count == round(paper.scenario.obstacle_count * scale)
    assert p.scenario.target_count == round(paper.scenario.target_count * scale)
    for kept in ("altitude", "obstacle_side", "obstacle_height", "obstacle_spacing", "target_max_obstacle_distance"):
        assert getattr(p.scenario, kept) == getattr(paper.scenario, kept), kept
    assert (p.agent.seeker, p.agent.dynamics, p.agent.estimator.noise_bound, p.world) == \
        (paper.agent.seeker, paper.agent.dynamics, paper.agent.estimator.noise_bound, paper.world)


@pytest.mark.parametrize("name, area", [("l-shape", 67500.0), ("hole", 80000.0)])
def test_a_polygon_preset_keeps_the_papers_densities_on_its_area(name, area):
    """X_T a polygon in the paper's box: the counts scale with X_T's area, the rest is the paper's."""
    p, paper = load_preset(name), load_preset("paper")
    assert p.scenario.search_area == p.agent.estimator.search_area and p.scenario.area().area == area
    assert p.scenario.region == paper.scenario.region and p.uav_count == 4
    scale = area / PAPER_AREA
    assert p.scenario.obstacle_count == round(paper.scenario.obstacle_count * scale)
    assert p.scenario.target_count == round(paper.scenario.target_count * scale)
    assert (p.agent.seeker, p.agent.dynamics, p.world) == (paper.agent.seeker, paper.agent.dynamics, paper.world)


def test_an_unknown_preset_is_refused_by_name():
    with pytest.raises(ValueError, match="unknown preset 'huge'"):
        load_preset("huge")


@pytest.mark.parametrize("name", PRESETS)
def test_preset_generates_valid_scenarios_the_world_accepts(name):
    from uav_search_world.parameters import WorldNodeParams, mission_world
    from uav_search_tools.runner import preset_scenario
    p = load_preset(name)
    region = p.scenario.area()                     # X_T: the region box, or the preset's polygon
    for seed in (1, 2):
        sc = preset_scenario(p, seed)
        assert len(sc.obstacles) == p.scenario.obstacle_count and len(sc.targets) == p.scenario.target_count
        boxes = [shapely.box(*row[:4]) for row in sc.obstacles]
        assert min(a.distance(b) for k, a in enumerate(boxes) for b in boxes[k + 1:]) >= p.scenario.obstacle_spacing
        union = shapely.union_all(boxes)
        for t in sc.targets:
            pt = shapely.Point(t.x, t.y)
            assert region.covers(pt) and not union.covers(pt) and any(t.detectable_cones)
            assert union.distance(pt) <= p.scenario.target_max_obstacle_distance
        assert [i for i, _ in sc.uavs] == list(p.fleet)
        assert all(region.covers(shapely.Point(s.x, s.y)) for _, s in sc.uavs)
        world_sc, world = mission_world(WorldNodeParams(seed=seed), p.scenario, p.world, p.agent, p.bounds)
        assert world.uav_ids == list(p.fleet) and np.array_equal(world_sc.obstacles, sc.obstacles)


@pytest.mark.parametrize("name", ["8uav-600m", "16uav-1km", "hole"])
def test_nodes_read_the_preset_file_as_the_in_process_runner_does(ros_context, tmp_path, name):
    """rcl parses mission.yaml then the preset (--params-file twice): the world draws the
    runner's scenario, the agents learn the fleet and the bounds from the file."""
    from uav_search_agent.ros.agent_node import AgentNode
    from uav_search_agent.protocol.signing import create_keystore
    from uav_search_tools.presets import mission_file
    from uav_search_tools.runner import preset_scenario
    from uav_search_world.world_node import WorldNode
    p = load_preset(name)
    keys = str(tmp_path / "keys")
    create_keystore(keys, list(p.fleet))
    args = ["--ros-args", "--params-file", mission_file(), "--params-file", p.file, "-p", f"keystore:={keys}"]
    world = WorldNode(context=ros_context, cli_args=args)
    agent = AgentNode(context=ros_context, cli_args=[*args, "-p", f"uav_id:={p.uav_count}"])
    try:
        expected = preset_scenario(p, 1)
        assert world.ids == list(p.fleet) and world.bounds == p.bounds
        assert world.scenario.to_dict() == expected.to_dict()
        assert agent.node_params.fleet == p.fleet and agent.bounds == p.bounds
        assert agent.agent.params == p.agent
    finally:
        world.destroy_node()
        agent.destroy_node()


@pytest.mark.parametrize("name", ["8uav-600m", "16uav-1km"])
def test_in_process_runner_flies_a_preset_without_violations(name, tmp_path):
    from uav_search_tools.runner import preset_mission, preset_scenario, run
    p = load_preset(name)
    records, summary, mission = run(preset_scenario(p, 3), preset_mission(p, duration=5.0), str(tmp_path), True,
                                    sets_steps={9})
    assert len(records) == 10 and summary["invariant_violations"] == 0 and summary["status"] == "completed"
    assert sorted(mission.agents) == list(p.fleet)
    assert all(a.params.estimator.region == p.scenario.region for a in mission.agents.values())
    assert min(records[-1]["unexplored_area_per_cone"]) < _area(p.scenario.region)     # the fleet saw something
    _check_map_figure(str(tmp_path), p)


def _check_map_figure(out, p):
    """Fig. 4 of a big fleet: the map spans the preset's region, every UAV has a track of its own colour."""
    from uav_search_tools import figures
    from uav_search_tools.mission_data import load
    fig, content = figures.map_figure(load(out), uav=p.uav_count)
    left = fig.axes[0]
    assert left.get_xlim() == (p.scenario.region[0], p.scenario.region[2])
    assert left.get_ylim() == (p.scenario.region[1], p.scenario.region[3])
    assert sorted(content["tracks"]) == list(p.fleet) and content["step"] == 9
    assert len({figures.colour(i) for i in p.fleet}) == p.uav_count
    figures.save(fig, os.path.join(out, "map"), ("png",))


def test_launcher_with_a_preset_equals_the_in_process_runner(tmp_path):
    """start --preset 8uav-600m, 5 s lockstep: 8 agent processes on DDS give exactly
    the in-process runner's per-step metrics; no message is refused by the bounds."""
    from uav_search_tools.runner import preset_mission, preset_scenario, run
    p = load_preset("8uav-600m")
    out = tmp_path / "mp"
    r = subprocess.run([resolve("uav_search_tools", "start"), "--preset", "8uav-600m", "--seed", "2", "--duration",
                        "5", "--out", str(out), "--no-figures"], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr + r.stdout
    multi = read_jsonl(out / "metrics.jsonl")
    records, _, _ = run(preset_scenario(p, 2), preset_mission(p, duration=5.0))
    assert len(multi) == len(records) == 10
    for a, b in zip(multi, records):
        for k in KEYS + ["uav_states"]:
            assert a[k] == b[k], (a["step"], k, a[k], b[k])
    summary = json.loads((out / "summary.json").read_text())
    assert summary["rejections"] == {} and summary["invariant_violations"] == 0 and len(summary["agents"]) == 8
    assert summary["estimate_bytes"]["max"] <= p.bounds.max_message_bytes


def test_montecarlo_runs_on_the_preset():
    from uav_search_tools.montecarlo import mission_params, parse_args
    p = load_preset("16uav-1km")
    params = mission_params("mpc-alpha1-0.05+loss0.1", 10.0, seed=3, preset=p)
    assert params.agent.estimator.region == p.scenario.region and params.agent.mpc.alpha1 == 0.05
    assert params.link.loss == 0.1 and params.planner == "mpc"
    assert parse_args(["--preset", "16uav-1km"]).out == os.path.join("results", "montecarlo-16uav-1km")
    assert parse_args([]).out == os.path.join("results", "montecarlo")


def test_scaling_benchmark_prints_rows_and_a_table_with_every_nodes_usage(tmp_path):
    """benchmark --scaling on the paper preset, 2 s per case: one JSON row per case
    (in-process, lockstep, realtime) with the figures each node recorded itself."""
    r = subprocess.run([resolve("uav_search_tools", "benchmark"), "--scaling", "--presets", "paper", "--duration", "2",
                        "--realtime-duration", "3", "--out", str(tmp_path)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr + r.stdout
    rows = [json.loads(line) for line in r.stdout.splitlines() if line.startswith("{")]
    assert [row["run"] for row in rows] == ["in-process", "multi-process lockstep", "multi-process realtime"]
    assert [row["simulated_s"] for row in rows] == [2.0, 2.0, 3.0]
    assert all(row["uavs"] == 4 and row["invariant_violations"] == 0 for row in rows)
    assert rows[0]["peak_rss_mib"] > 0 and rows[0]["uav_step_ms"] > 0
    for row in rows[1:]:
        assert row["world_usage"]["cpu_s"] > 0 and row["agent_peak_rss_mib_max"] >= row["agent_peak_rss_mib_median"] > 0
        assert row["estimate_bytes"]["per_uav_per_second"] > 0 and row["plan_bytes"]["per_uav_per_second"] > 0
        assert row["cpu_s_all_processes"] > row["world_usage"]["cpu_s"] + 4 * 0.1    # the world and 4 agents
    assert "| paper | 4 | 0.09 |" in r.stdout


def test_the_launchers_options_win_over_the_preset(tmp_path):
    """start --preset 8uav-600m --uavs 3: 3 UAVs on the preset's region. Every node
    loads one file, the mission's parameters.yaml (mission.yaml with the preset's
    overrides), so that the launcher's -p arguments win over it."""
    from uav_search_agent.params_io import read_params_file
    out = tmp_path / "three"
    r = subprocess.run([resolve("uav_search_tools", "start"), "--preset", "8uav-600m", "--uavs", "3", "--duration", "1",
                        "--out", str(out), "--no-figures"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr + r.stdout
    summary = json.loads((out / "summary.json").read_text())
    assert sorted(summary["agents"]) == ["uav1", "uav2", "uav3"] and summary["status"] == "completed"
    assert all(sorted(row["uav_states"]) == ["1", "2", "3"] for row in read_jsonl(out / "metrics.jsonl"))
    params = read_params_file(out / "parameters.yaml")
    assert params["estimator.region"] == [0.0, 0.0, 600.0, 600.0] and params["scenario.target_count"] == 40
