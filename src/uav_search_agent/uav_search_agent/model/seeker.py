"""Seeker field of view (paper eq. 2-3) and its per-cone parts F_{i,l} (eq. 11).

The seeker is a rectangular pyramid of n_i = 4 unit vectors. Its axis lies in
the UAV's vertical plane of symmetry, depressed by ``depression`` (3pi/8) below
the longitudinal axis; its half-apertures are aperture / 2 in azimuth and in
elevation, taken as the half-angles of a rectangular frustum (corner
direction = axis +- tan(az/2) right +- tan(el/2) up_cam). With the paper's
numbers the ground footprint is a trapezoid from below the UAV (76.6 m wide)
to 100 m ahead (108.2 m wide).
"""
from dataclasses import dataclass
from functools import lru_cache
import math

import numpy as np
import shapely
from shapely.geometry import Polygon

from uav_search_agent.model.cones import paper_cones
from uav_search_agent.parameters import in_range


@dataclass(frozen=True)
class SeekerParams:
    depression: float = 3 * math.pi / 8          # axis below the longitudinal axis, rad
    aperture_azimuth: float = math.pi / 4        # rad, full angle
    aperture_elevation: float = math.pi / 4      # rad, full angle

    def validate(self):
        """The ranges (parameters.py) keep depression within (aperture_elevation / 2,
        pi - aperture_elevation / 2): every edge of the pyramid looks down."""
        return in_range(self, "seeker.")


def corner_directions(heading, params):
    """The 4 unit vectors v^F_{i,m} of eq. (2) in the map frame, for flight path angle 0."""
    d = params.depression
    axis = np.array([math.cos(d), 0.0, -math.sin(d)])
    up = np.array([math.sin(d), 0.0, math.cos(d)])
    right = np.array([0.0, -1.0, 0.0])
    ta, te = math.tan(params.aperture_azimuth / 2), math.tan(params.aperture_elevation / 2)
    body = [axis + sa * ta * right + se * te * up for sa, se in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    c, s = math.cos(heading), math.sin(heading)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return np.array([rot @ (v / np.linalg.norm(v)) for v in body])


def fov_orientation(heading, params):
    """Mean of the corner directions, normalised: eq. (3)."""
    bx, by, bz = _body_orientation(params)
    c, s = math.cos(heading), math.sin(heading)
    return np.array([c * bx - s * by, s * bx + c * by, bz])


@lru_cache(maxsize=64)
def _body_orientation(params):
    s = corner_directions(0.0, params).sum(axis=0)
    return tuple(s / np.linalg.norm(s))


@lru_cache(maxsize=64)
def _body_footprint(params, altitude):
    """Ground corners relative to the UAV for heading 0, (4, 2)."""
    dirs = corner_directions(0.0, params)
    if np.any(dirs[:, 2] >= -1e-9):
        raise ValueError("a seeker edge does not reach the ground")
    return dirs[:, :2] * (altitude / -dirs[:, 2])[:, None]


def footprint_corners(x, y, z, heading, params):
    """Counter-clockwise ground corners (4, 2) of F_i (eq. 2 cut by z = 0)."""
    body = _body_footprint(params, float(z))
    c, s = math.cos(heading), math.sin(heading)
    pts = body @ np.array([[c, s], [-s, c]]) + np.array([x, y])
    return pts if _signed_area(pts) > 0 else pts[::-1]


def footprint(state, params):
    """F_i(x^u_i) on the ground as a shapely Polygon."""
    return Polygon(footprint_corners(state.x, state.y, state.z, state.heading, params))


def reach(params, altitude):
    """Largest horizontal distance from the UAV to a point of its footprint, m."""
    return float(np.max(np.linalg.norm(_body_footprint(params, float(altitude)), axis=1)))


def _signed_area(pts):
    x, y = pts[:, 0], pts[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


class ConeGeometry:
    """Ground sets seen from each cone: for a UAV at (x_u, z_u), the ground points
    x with x_u - x in C_l are x_u,xy - S_l(z_u), S_l the section of eq. (7) at
    height z_u (exact where the footprint is, see Cone.section)."""

    def __init__(self, cones=None, far=1.0e4):
        self.cones = list(cones) if cones is not None else paper_cones()
        self.far = far
        self._sections = {}

    def mirrored_section(self, index, altitude):
        key = (index, round(float(altitude), 9))
        if key not in self._sections:
            self._sections[key] = -self.cones[index].section(altitude, self.far)
        return self._sections[key]

    def cone_footprints(self, state, params):
        """(F_i, [F_{i,l} for l = 1..L]) at x^u_i: eqs. (2) and (11), exact polygons."""
        fp = footprint(state, params)
        coords, ring_of = self._closed_sections(state.z)
        parts = shapely.polygons(shapely.linearrings(coords + np.array([state.x, state.y]), indices=ring_of))
        return fp, list(shapely.intersection(fp, parts))

    def _closed_sections(self, altitude):
        """The closed rings of every mirrored section at ``altitude``, stacked, and
        the ring index of each vertex (one vectorised construction per call)."""
        key = ("rings", round(float(altitude), 9))
        if key not in self._sections:
            rings = [self.mirrored_section(i, altitude) for i in range(len(self.cones))]
            rings = [np.vstack([r, r[:1]]) for r in rings]
            self._sections[key] = (np.concatenate(rings), np.repeat(np.arange(len(rings)), [len(r) for r in rings]))
        return self._sections[key]
