"""Any region polygon X_T (estimator.search_area, model/area.py): refused with one
line when unusable, the estimator's initial sets are X_T tiled, scenarios draw
inside it, the guarantee holds on polygon worlds, a concave region is searched
to its certificate, the figures draw it, and a field from a map converts to the
local ENU frame within the documented bound."""
from dataclasses import replace
import json
import math

import numpy as np
import pytest
import shapely
import yaml

from uav_search_agent.estimation.estimator import EstimatorParams, SetMembershipEstimator
from uav_search_agent.model.area import MAX_AREA_VERTICES, search_area
from uav_search_tools.runner import Mission, MissionParams
from uav_search_world.scenario import Scenario, ScenarioParams, generate
from uav_search_world.truth import invariant_violations

L_SHAPE = "POLYGON ((0 0, 300 0, 300 150, 150 150, 150 300, 0 300, 0 0))"
HOLE = "POLYGON ((0 0, 300 0, 300 300, 0 300, 0 0), (100 100, 100 200, 200 200, 200 100, 100 100))"
TWO_FIELDS = "MULTIPOLYGON (((0 0, 120 0, 120 300, 0 300, 0 0)), ((180 0, 300 0, 300 300, 180 300, 180 0)))"
SMALL_L = "POLYGON ((0 0, 150 0, 150 75, 75 75, 75 150, 0 150, 0 0))"


def _ring(n):
    a = np.linspace(0, 2 * math.pi, n, endpoint=False)
    return shapely.Polygon(np.column_stack([150 + 100 * np.cos(a), 150 + 100 * np.sin(a)])).wkt


@pytest.mark.parametrize("wkt, reason", [
    ("POLYGON ((0 0, 10 0", "is not WKT"),
    ("LINESTRING (0 0, 10 10)", "must be a POLYGON or MULTIPOLYGON, got a LineString"),
    ("POLYGON EMPTY", "has no area"),
    ("POLYGON ((0 0, 100 100, 100 0, 0 100, 0 0))", "is not a valid polygon"),
    ("POLYGON ((0 0, 400 0, 400 100, 0 100, 0 0))", "is not inside estimator.region"),
    (_ring(MAX_AREA_VERTICES + 1), f"more than {MAX_AREA_VERTICES}"),
])
def test_an_unusable_search_area_is_refused_with_one_line(wkt, reason):
    with pytest.raises(ValueError) as e:
        replace(EstimatorParams(), search_area=wkt).validate()
    assert str(e.value).startswith("estimator.search_area ") and reason in str(e.value)
    assert "\n" not in str(e.value)


def test_a_bad_search_area_stops_a_node_with_exit_2_and_one_line(keystore):
    import subprocess
    from test_ros_run import resolve
    wkt = "POLYGON ((0 0, 400 0, 400 9, 0 9, 0 0))"
    r = subprocess.run([resolve("uav_search_agent", "agent"), "--ros-args", "-p", "uav_id:=1",
                        "-p", f"estimator.search_area:='{wkt}'", "-p", f"keystore:={keystore}"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert "estimator.search_area is not inside estimator.region" in r.stderr


@pytest.mark.parametrize("wkt", [L_SHAPE, HOLE, TWO_FIELDS])
def test_the_initial_sets_are_the_area_tiled(wkt):
    params = replace(EstimatorParams(), search_area=wkt).validate()
    est = SetMembershipEstimator(8, params)
    area = search_area(params)
    for l in range(8):
        xbar = shapely.union_all(est.unexplored.pieces[l])
        assert xbar.symmetric_difference(area).area < 1e-9
    assert est.unexplored_area() == pytest.approx(area.area)
    outside = ~shapely.intersects(shapely.buffer(area, -1e-6), est.tiling.boxes)
    assert np.all(shapely.is_empty(est.unexplored.pieces[:, outside]))
    inside = shapely.covers(area, est.tiling.boxes)
    assert all(p is b for p, b in zip(est.unexplored.pieces[0, inside], est.tiling.boxes[inside]))


def test_the_default_area_is_the_box_and_its_sets_the_tiles_themselves():
    est = SetMembershipEstimator(8)
    assert search_area(est.params).equals(shapely.box(0, 0, 300, 300))
    assert all(p is b for p, b in zip(est.unexplored.pieces[3], est.tiling.boxes))


def test_a_simplified_set_is_clipped_to_the_area():
    params = replace(EstimatorParams(), search_area=L_SHAPE, max_vertices=16).validate()
    est = SetMembershipEstimator(8, params)
    wavy = shapely.Polygon([(140 + 12 * math.cos(a), 140 + 12 * math.sin(a)) for a in np.linspace(0, 6.28, 60)])
    out = est._tidy(wavy)
    assert out.covers(wavy.intersection(search_area(params))) and search_area(params).covers(out)


@pytest.mark.parametrize("wkt", [L_SHAPE, HOLE])
def test_scenarios_draw_targets_obstacles_and_starts_inside_the_area(wkt):
    params = replace(ScenarioParams(), search_area=wkt, target_count=8, obstacle_count=5)
    area = params.area()
    for seed in range(40):
        sc = generate(seed, params)
        assert len(sc.targets) == 8 and all(area.contains(shapely.Point(t.x, t.y)) for t in sc.targets)
        assert all(area.contains(shapely.Point((r[0] + r[2]) / 2, (r[1] + r[3]) / 2)) for r in sc.obstacles)
        assert all(area.contains(shapely.Point(s.x, s.y)) for _, s in sc.uavs)
    assert sc.rejections.get("target_outside_area", 0) > 0


def test_the_default_scenario_draws_as_before():
    """An empty search area draws nothing more: the same scenario as the region box's."""
    a, b = generate(5, ScenarioParams()), generate(5, replace(ScenarioParams(), search_area=""))
    assert a.to_dict() == b.to_dict() and not any("area" in k for k in a.rejections)


def test_a_scenario_file_carries_its_area_and_the_world_checks_it(tmp_path):
    from uav_search_agent.agent import AgentParams
    from uav_search_agent.protocol.message_bounds import MessageBounds
    from uav_search_world.parameters import WorldNodeParams, mission_world
    from uav_search_world.world import WorldParams
    path = str(tmp_path / "s.yaml")
    generate(3, replace(ScenarioParams(), search_area=HOLE)).save(path)
    assert Scenario.load(path).params.search_area == HOLE
    model = AgentParams()
    node = WorldNodeParams(scenario_file=path, keystore="k")
    with pytest.raises(ValueError, match="search_area .* is not the UAV model's '' .estimator.search_area"):
        mission_world(node, ScenarioParams(), WorldParams(), model, MessageBounds())
    holed = replace(model, estimator=replace(model.estimator, search_area=HOLE))
    scenario, _ = mission_world(node, ScenarioParams(), WorldParams(), holed, MessageBounds())
    assert scenario.params.search_area == HOLE
    scenario.targets[1].x, scenario.targets[1].y = 150.0, 150.0             # in the hole: outside X_T
    scenario.save(path)
    with pytest.raises(ValueError, match=r"^targets \[2\] of the scenario lie outside X_T"):
        mission_world(node, ScenarioParams(), WorldParams(), holed, MessageBounds())


def _polygon_scenario(seed, wkt, region=(0.0, 0.0, 300.0, 300.0), **kw):
    return generate(seed, replace(ScenarioParams(), region=region, uav_start_region=region, search_area=wkt, **kw))


@pytest.mark.parametrize("seed, wkt", [(11, L_SHAPE), (12, HOLE), (13, TWO_FIELDS), (14, L_SHAPE), (15, HOLE)])
def test_the_invariant_holds_on_polygon_worlds(seed, wkt):
    scen = _polygon_scenario(seed, wkt, uav_count=3)
    m = Mission(scen, MissionParams(duration=12.0, planner="mpc" if seed % 2 else "lawnmower"))
    area = scen.params.area()
    for _ in range(m.steps):
        record = m.step()
        assert record["invariant_violations"] == 0
        for i, a in m.agents.items():
            assert invariant_violations(i, a.estimator, scen.targets) == []
            assert a.params.estimator.search_area == wkt
            assert area.buffer(1.5).covers(shapely.union_all(a.estimator.unexplored.pieces.ravel()))


@pytest.mark.parametrize("planner", ["lawnmower", "cover"])
def test_a_small_l_shaped_region_is_searched_to_its_certificate(tmp_path, planner):
    """The lawnmower flies its lanes over the bounding box (slower, but every point of the
    L is flown over); the cover planner's lanes follow X_T (lanes.strip_extent)."""
    from uav_search_tools.runner import run
    region = (0.0, 0.0, 150.0, 150.0)
    scen = _polygon_scenario(4, SMALL_L, region, uav_count=2, obstacle_count=1, target_count=2)
    params = MissionParams(duration=240.0, planner=planner, stop_when_certified=True)
    records, summary, _ = run(scen, params, str(tmp_path), False)
    assert summary["invariant_violations"] == 0
    assert summary["time_to_certify"] is not None, summary["unexplored_area_end"]
    assert records[0]["unexplored_area"] <= shapely.from_wkt(SMALL_L).area + 1e-6


def test_the_map_figure_draws_the_area_and_its_holes(tmp_path):
    from uav_search_tools import figures
    from uav_search_tools.mission_data import load
    from uav_search_tools.runner import run
    scen = _polygon_scenario(2, HOLE, uav_count=2)
    run(scen, MissionParams(duration=2.0, planner="lawnmower"), str(tmp_path), True, sets_steps={3})
    data = load(str(tmp_path))
    assert data.search_area == HOLE
    fig, content = figures.map_figure(data)
    outside = [p for ax in fig.axes for p in ax.patches if p.get_gid() == "outside_area"]
    assert len(outside) == 2                       # both panels
    assert outside[0].get_path().contains_point((150.0, 150.0))          # the hole is hatched
    assert not outside[0].get_path().contains_point((1.0, 1.0))          # X_T is not
    assert content["unexplored_area"] > 0
    figures.plt.close(fig)


# --- a field from a map ------------------------------------------------------------
def _exact_enu(lat, lon, origin):
    """The exact local ENU frame: WGS84 ECEF rotated onto the origin's tangent plane."""
    from uav_search_tools.area import WGS84_A, WGS84_E2

    def ecef(la, lo):
        la, lo = np.radians(la), np.radians(lo)
        n = WGS84_A / np.sqrt(1 - WGS84_E2 * np.sin(la) ** 2)
        return np.array([n * np.cos(la) * np.cos(lo), n * np.cos(la) * np.sin(lo), n * (1 - WGS84_E2) * np.sin(la)])
    d = ecef(lat, lon) - ecef(*origin)
    la, lo = np.radians(origin[0]), np.radians(origin[1])
    east = np.array([-np.sin(lo), np.cos(lo), 0.0])
    north = np.array([-np.sin(la) * np.cos(lo), -np.sin(la) * np.sin(lo), np.cos(la)])
    return float(d @ east), float(d @ north)


@pytest.mark.parametrize("lat0", [0.0, 30.0, 48.1, 60.0, 75.0, -45.0])
def test_the_map_conversion_stays_within_its_error_bound(lat0):
    from uav_search_tools.area import enu, error_bound
    origin = (lat0, 7.3)
    for d in (500.0, 2000.0, 8000.0):
        for th in np.linspace(0, 2 * math.pi, 24, endpoint=False):
            # a point d from the origin in the equirectangular frame, back to lat/lon
            x1, y1 = enu(origin[1] + 1e-3, origin[0] + 1e-3, origin)
            lon = origin[1] + 1e-3 * d * math.cos(th) / x1
            lat = origin[0] + 1e-3 * d * math.sin(th) / y1
            x, y = enu(lon, lat, origin)
            ex, ey = _exact_enu(lat, lon, origin)
            assert math.hypot(x - ex, y - ey) <= error_bound(math.hypot(x, y), lat0)


def test_the_area_tool_prints_a_region_the_model_accepts(tmp_path, capsys):
    from uav_search_tools.area import main
    field = {"type": "Feature", "geometry": {"type": "Polygon", "coordinates": [
        [[11.0, 48.0], [11.004, 48.0], [11.004, 48.0015], [11.002, 48.0015], [11.002, 48.003], [11.0, 48.003],
         [11.0, 48.0]]]}}
    path = tmp_path / "field.geojson"
    path.write_text(json.dumps(field))
    assert main(["--geojson", str(path), "--origin", "48.0,11.0"]) == 0
    out = yaml.safe_load(capsys.readouterr().out)["estimator"]
    params = replace(EstimatorParams(), region=tuple(out["region"]), search_area=out["search_area"]).validate()
    area = search_area(params)
    assert area.area == pytest.approx(297.6 * 333.6 - 148.8 * 166.8, rel=0.01)      # the L, 0.004 x 0.003 deg
    assert area.contains(shapely.Point(1.0, 1.0)) and not area.contains(shapely.Point(250.0, 250.0))
    path.write_text(json.dumps({"type": "Point", "coordinates": [11.0, 48.0]}))
    assert main(["--geojson", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not a Polygon or MultiPolygon" in err
