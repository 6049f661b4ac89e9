"""World model: line of sight, assumption (10), scenarios, detections, communication."""

import numpy as np
import shapely

from uav_search_agent.model.dynamics import UavState
from uav_search_agent.model.seeker import ConeGeometry, SeekerParams, reach
from uav_search_world.scenario import Scenario, ScenarioParams, Target, generate
from uav_search_world.visibility import detectable_cones, ground_shadows, line_of_sight, shadow
from uav_search_world.world import World, WorldParams

BOX = np.array([[100.0, 100.0, 150.0, 150.0, 85.0]])


def test_line_of_sight_past_and_through_a_box():
    target = [90.0, 125.0, 0.0]
    assert not line_of_sight([200.0, 125.0, 100.0], target, BOX)[0]      # over the box, too low
    assert line_of_sight([0.0, 125.0, 100.0], target, BOX)[0]           # from the open side
    assert line_of_sight([90.0, 300.0, 100.0], target, BOX)[0]          # beside the box
    assert not line_of_sight([125.0, 125.0, 50.0], [125.0, 125.0, 200.0], BOX)[0]  # vertical, through
    got = line_of_sight(np.array([[200.0, 125.0, 100.0], [0.0, 125.0, 100.0]]), target, BOX)
    assert list(got) == [False, True]


def test_shadow_contains_exactly_the_hidden_viewpoints():
    target = (90.0, 125.0)
    sh = shadow(target, BOX[0], 100.0, 500.0)
    rng = np.random.default_rng(0)
    pts = rng.uniform(-100, 400, size=(4000, 2))
    pts = pts[np.hypot(pts[:, 0] - 90, pts[:, 1] - 125) < 450]
    hidden = ~line_of_sight(np.column_stack([pts, np.full(len(pts), 100.0)]), [90.0, 125.0, 0.0], BOX)
    import shapely
    inside = shapely.contains_xy(sh, pts[:, 0], pts[:, 1])
    assert np.array_equal(hidden, inside)


def test_ground_shadows_are_exactly_the_ground_hidden_from_the_uav():
    """Random ground points: inside the shadow iff the line of sight is blocked
    (points within 1 mm of the shadow's boundary are left out); a low box and a
    box taller than the UAV."""
    import shapely
    boxes = np.array([[100, 100, 140, 130, 25.0], [200, 40, 215, 90, 60.0]])
    rng = np.random.default_rng(0)
    for uav in ([60.0, 80.0, 50.0], [230.0, 150.0, 40.0]):
        hidden = ground_shadows(uav, boxes, (0, 0, 300, 300))
        pts = rng.uniform(0, 300, (4000, 2))
        keep = shapely.distance(hidden.boundary, shapely.points(pts)) > 1e-3
        pts = pts[keep]
        inside = shapely.contains_xy(hidden, pts[:, 0], pts[:, 1])
        seen = line_of_sight(np.array(uav), np.column_stack([pts, np.zeros(len(pts))]), boxes)
        assert np.array_equal(inside, ~seen)
        assert 0 < inside.sum() < len(pts)


def test_assumption_10_per_cone_next_to_a_wall():
    g = ConeGeometry()
    ok = detectable_cones((95.0, 125.0), BOX, g, 100.0, reach(SeekerParams(), 100.0))
    # a target 5 m west of an 85 m box: every cone looking from the east is hidden
    assert not ok[0] and not ok[4]
    # the western cones see it
    assert ok[2]
    far = detectable_cones((20.0, 20.0), np.zeros((0, 5)), g, 100.0, 200.0)
    assert all(far)


def test_generator_follows_the_papers_rules_and_reports_rejections():
    s = generate(3)
    assert len(s.obstacles) == 7 and len(s.targets) == 10 and len(s.uavs) == 4
    sides = s.obstacles[:, 2:4] - s.obstacles[:, 0:2]
    assert np.all((sides >= 40) & (sides <= 60))
    assert np.all((s.obstacles[:, 4] >= 80) & (s.obstacles[:, 4] <= 90))
    import shapely
    boxes = [shapely.box(*o[:4]) for o in s.obstacles]
    for a in range(7):
        for b in range(a + 1, 7):
            assert boxes[a].distance(boxes[b]) >= 20
    for t in s.targets:
        p = shapely.Point(t.x, t.y)
        assert not any(b.covers(p) for b in boxes)
        assert min(b.distance(p) for b in boxes) <= ScenarioParams().target_max_obstacle_distance
        assert any(t.detectable_cones)
    assert sum(s.rejections.values()) > 0
    assert generate(3).to_dict() == s.to_dict()           # same seed, same scenario


def test_scenario_yaml_round_trip(tmp_path):
    s = generate(4)
    s.save(tmp_path / "s.yaml")
    assert Scenario.load(tmp_path / "s.yaml").to_dict() == s.to_dict()


def test_detections_are_inside_the_noise_box_and_deterministic():
    scen = Scenario(1, ScenarioParams(), np.zeros((0, 5)), [Target(1, 150.0, 100.0, [True] * 8)],
                    [(1, UavState(100.0, 100.0, 100.0, heading=0.0)), (2, UavState(100.0, 250.0, 100.0))])
    w = World(scen)
    obs = w.observe(1)
    assert set(obs.detections) == {1}
    y = obs.detections[1]
    assert abs(y[0] - 150.0) <= 5 and abs(y[1] - 100.0) <= 5
    assert World(scen).observe(1).detections == obs.detections
    assert w.observe(2).detections == {}
    assert w.neighbours() == {1: {2}, 2: {1}}
    far = Scenario(1, ScenarioParams(), np.zeros((0, 5)), [],
                   [(1, UavState(0.0, 0.0)), (2, UavState(250.0, 250.0))])
    assert World(far, WorldParams(comm_range=200.0)).links() == []


def test_world_markers_draw_the_search_area_with_its_holes():
    """RViz: the boundary of X_T, outer ring and hole, one LINE_LIST segment per edge."""
    from builtin_interfaces.msg import Time
    from visualization_msgs.msg import Marker
    from uav_search_world.ros.markers import world_markers
    area = shapely.from_wkt("POLYGON ((0 0, 300 0, 300 300, 0 300, 0 0), "
                            "(100 100, 100 200, 200 200, 200 100, 100 100))")
    out = world_markers(np.zeros((0, 5)), [], {}, {}, Time(), area)
    (m,) = [m for m in out.markers if m.ns == "search_area"]
    assert m.type == Marker.LINE_LIST and len(m.points) == 2 * 8
    assert {(p.x, p.y) for p in m.points} >= {(100.0, 100.0), (300.0, 300.0)}
    assert not [m for m in world_markers(np.zeros((0, 5)), [], {}, {}, Time()).markers if m.ns == "search_area"]
