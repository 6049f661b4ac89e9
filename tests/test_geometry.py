"""Hand-computed geometry: cones (7)-(9), seeker footprint (2)-(3), F_{i,l} (11), dynamics (28)."""
import math

import numpy as np
import pytest
from shapely.geometry import Point

from uav_search_agent.model.cones import classify, paper_cones, unit
from uav_search_agent.model.dynamics import DynamicsParams, UavState, step
from uav_search_agent.model.seeker import ConeGeometry, SeekerParams, footprint_corners, fov_orientation, reach

SEEKER = SeekerParams()


def test_paper_cones_have_the_papers_generators():
    cones = paper_cones()
    assert len(cones) == 8
    # cone 1 looks from +x: edges at azimuth -pi/4 and pi/4 (v1 of the paper is (1/sqrt2, -1/sqrt2, 0))
    assert np.allclose(cones[0].generators[0], [1 / math.sqrt(2), -1 / math.sqrt(2), 0.0])
    assert np.allclose(cones[0].generators[3], [1 / (2 * math.sqrt(2)), -1 / (2 * math.sqrt(2)), math.sqrt(3) / 2])
    assert np.allclose(cones[4].generators[2], [0, 0, 1])

def test_cone_orientations_by_hand():
    """Eq. (9), v^c_l = (sum of the generators) / its norm, from the paper's generators.

    Cone 1 (low, east): (1/sqrt2)(1, -1, 0), (1/sqrt2)(1, 1, 0), and at elevation pi/3
    (cos pi/3 = 1/2) (1/(2 sqrt2))(1, +-1, 0) + (0, 0, sqrt3/2).
      sum = (2/sqrt2 + 2/(2 sqrt2), 0, 2 sqrt3/2) = (3/sqrt2, 0, sqrt3); |sum|^2 = 9/2 + 3 = 15/2
      v^c_1 = (sqrt(9/15), 0, sqrt(6/15)) = (sqrt 0.6, 0, sqrt 0.4) = (0.7745967, 0, 0.6324555).
    Cone 5 (high, east): the two elevated generators and v9 = (0, 0, 1).
      sum = (2/(2 sqrt2), 0, sqrt3 + 1) = (0.7071068, 0, 2.7320508);
      |sum|^2 = 1/2 + (1 + sqrt3)^2 = 4.5 + 2 sqrt3 = 7.9641016, |sum| = 2.8220740
      v^c_5 = (0.7071068 / 2.8220740, 0, 2.7320508 / 2.8220740) = (0.2505628, 0, 0.9681003).
    Cones 2, 3 (and 6, 7) are the same turned by pi/2, pi: north and west.
    """
    cones = paper_cones()
    assert cones[0].orientation == pytest.approx([0.7745967, 0.0, 0.6324555], abs=1e-7)
    assert cones[4].orientation == pytest.approx([0.2505628, 0.0, 0.9681003], abs=1e-7)
    assert cones[1].orientation == pytest.approx([0.0, 0.7745967, 0.6324555], abs=1e-7)
    assert cones[6].orientation == pytest.approx([-0.2505628, 0.0, 0.9681003], abs=1e-7)


def test_cones_partition_the_upper_half_space():
    rng = np.random.default_rng(0)
    d = rng.normal(size=(5000, 3))
    d[:, 2] = np.abs(d[:, 2]) + 1e-3
    inside = np.array([c.contains(d) for c in paper_cones()])
    assert np.all(inside.sum(axis=0) >= 1)            # covered
    interior = inside.sum(axis=0) == 1
    assert interior.mean() > 0.99                       # overlaps only on boundaries


def test_cone_membership_by_hand():
    cones = paper_cones()
    assert classify(cones, [unit(0.0, 0.3)])[0] == 0               # east, low
    assert classify(cones, [unit(math.pi / 2, 0.3)])[0] == 1       # north, low
    assert classify(cones, [unit(math.pi, 1.3)])[0] == 6           # west, high
    assert classify(cones, [[0.01, 0.0, 1.0]])[0] == 4             # near zenith, east side
    # the low/high boundary is the plane through the elevated generators, not an
    # elevation band: at the sector edge (azimuth pi/4) it is at pi/3 exactly ...
    assert classify(cones, [unit(math.pi / 4 - 1e-6, math.pi / 3 - 1e-3)])[0] == 0
    # ... but mid-sector the plane is higher: atan(tan(pi/3) / cos(pi/4)) = 67.8 deg
    mid = math.atan(math.tan(math.pi / 3) / math.cos(math.pi / 4))
    assert classify(cones, [unit(0.0, mid + 1e-3)])[0] == 4
    assert classify(cones, [unit(0.0, mid - 1e-3)])[0] == 0


def test_footprint_corners_by_hand():
    c = footprint_corners(0.0, 0.0, 100.0, 0.0, SEEKER)
    t = math.tan(math.pi / 8)
    near = t * 100 / (math.sin(3 * math.pi / 8) + t * math.cos(3 * math.pi / 8))     # 38.27 m
    far_x = 100.0                                                                        # depression pi/4
    far_y = t * 100 / (math.sin(3 * math.pi / 8) - t * math.cos(3 * math.pi / 8))     # 54.12 m
    expected = {(0.0, near), (0.0, -near), (far_x, far_y), (far_x, -far_y)}
    got = {tuple(np.round(p, 6)) for p in c}
    assert got == {tuple(np.round(p, 6)) for p in expected}
    assert near == pytest.approx(38.268, abs=1e-3) and far_y == pytest.approx(54.120, abs=1e-3)
    assert reach(SEEKER, 100.0) == pytest.approx(math.hypot(100, far_y))
    # rotated with the heading
    c90 = footprint_corners(10.0, 20.0, 100.0, math.pi / 2, SEEKER)
    assert {tuple(np.round(p, 6)) for p in c90} == {tuple(np.round((10 - y, 20 + x), 6)) for x, y in expected}


def test_fov_orientation_is_the_mean_corner_direction():
    v = fov_orientation(0.0, SEEKER)
    assert np.isclose(np.linalg.norm(v), 1.0)
    assert v[1] == pytest.approx(0.0, abs=1e-12) and v[0] > 0 and v[2] < 0


def test_cone_footprints_partition_the_footprint_and_match_membership():
    g = ConeGeometry()
    state = UavState(100.0, 100.0, 100.0, heading=0.0)
    fov, parts = g.cone_footprints(state, SEEKER)
    assert sum(p.area for p in parts) == pytest.approx(fov.area, rel=1e-9)
    # (130, 100): x_u - x = (-30, 0, 100), elevation 73.3 deg > 67.8, west -> high west cone (index 6)
    assert parts[6].contains(Point(130, 100))
    assert not any(parts[l].contains(Point(130, 100)) for l in range(8) if l != 6)
    # (150, 100): elevation 63.4 deg, below the mid-sector boundary -> low west cone (index 2)
    assert parts[2].contains(Point(150, 100))
    assert parts[2].contains(Point(190, 100))
    # the UAV flies east, so nothing is seen from the east cones
    assert parts[0].area == 0 and parts[4].area == 0


def test_dynamics_straight_and_turning():
    p = DynamicsParams()
    s = step(UavState(0.0, 0.0, 100.0, heading=0.0), 0.0, p)
    assert (s.x, s.y) == pytest.approx((8.3, 0.0))
    s = UavState(0.0, 0.0, 100.0, heading=0.0, yaw_rate=0.2)
    n = step(s, 0.0, p)
    # psi += T_d r per sub-step: after T = 0.5 s, psi = 0.1 rad
    assert n.heading == pytest.approx(0.1)
    assert math.hypot(n.x, n.y) == pytest.approx(8.3, rel=1e-3)
    # the input drives the yaw-rate derivative and is clipped; r is clipped to its bound
    n = step(UavState(0, 0, 100), 10.0, p)
    assert n.yaw_rate_derivative == p.input_bound
    assert n.yaw_rate == pytest.approx(p.input_bound * p.period)
    s = UavState(0, 0, 100, yaw_rate=p.yaw_rate_bound)
    assert step(s, p.input_bound, p).yaw_rate == p.yaw_rate_bound


def test_bad_parameters_are_refused():
    with pytest.raises(ValueError, match="period"):
        DynamicsParams(period=-1.0).validate()
    with pytest.raises(ValueError, match="depression"):
        SeekerParams(depression=0.1).validate()
