"""Polyhedral observation cones C_l(O), paper eq. (7)-(9).

A cone is the conic hull of unit generators in the half-space z >= 0. A
viewpoint x' sees a ground point x from cone l when x' - x lies in C_l, eq. (8).
"""
from dataclasses import dataclass
from functools import cached_property
import math

import numpy as np


def unit(azimuth, elevation):
    """Unit vector from azimuth (from +x, counter-clockwise) and elevation."""
    return np.array([math.cos(elevation) * math.cos(azimuth),
                     math.cos(elevation) * math.sin(azimuth),
                     math.sin(elevation)])


@dataclass(frozen=True)
class Cone:
    """C_l(O) = {sum a_m v_{l,m}, a_m >= 0}, eq. (7). ``generators`` is (n, 3)."""

    generators: np.ndarray

    @cached_property
    def orientation(self):
        """Mean generator direction, eq. (9)."""
        s = self.generators.sum(axis=0)
        return s / np.linalg.norm(s)

    @cached_property
    def facet_normals(self):
        """Inward normals n of the facets: d is in the cone iff n . d >= 0 for all."""
        axis = self.orientation
        ref = np.cross(axis, [0.0, 0.0, 1.0] if abs(axis[2]) < 0.9 else [1.0, 0.0, 0.0])
        ref /= np.linalg.norm(ref)
        ref2 = np.cross(axis, ref)
        g = self.generators
        order = np.argsort(np.arctan2(g @ ref2, g @ ref))
        g = g[order]
        normals = np.cross(g, np.roll(g, -1, axis=0))
        normals *= np.sign(normals @ axis)[:, None]
        return normals / np.linalg.norm(normals, axis=1)[:, None]

    def contains(self, directions, tol=1e-12):
        """Boolean per row of ``directions`` (k, 3): inside the closed cone."""
        d = np.atleast_2d(directions)
        return np.all(d @ self.facet_normals.T >= -tol * np.linalg.norm(d, axis=1)[:, None], axis=1)

    def section(self, height, far):
        """Vertices (convex, counter-clockwise) of {d in C : d_z = height}, projected on xy.

        Horizontal generators make the section unbounded; it is cut at distance
        ``far`` along them, so the result is exact inside a disk of radius about
        ``far * cos(spread / 2)`` around the origin.
        """
        g = self.generators
        tips = [height * v[:2] / v[2] for v in g if v[2] > 1e-12]
        rays = [v[:2] / np.linalg.norm(v[:2]) for v in g if v[2] <= 1e-12]
        if not tips:
            raise ValueError("a cone needs at least one generator with z > 0")
        pts = list(tips) + [t + far * r for t in tips for r in rays]
        return _convex_hull(np.array(pts))


def _convex_hull(points):
    """Counter-clockwise convex hull (monotone chain) of (n, 2) points."""
    pts = sorted(map(tuple, np.round(points, 12)))
    if len(pts) <= 2:
        return np.array(pts)

    def half(seq):
        out = []
        for p in seq:
            while len(out) >= 2 and _cross(out[-2], out[-1], p) <= 0:
                out.pop()
            out.append(p)
        return out

    lower, upper = half(pts), half(reversed(pts))
    return np.array(lower[:-1] + upper[:-1])


def _cross(o, a, b):
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def paper_cones():
    """The paper's L = 8 cones (Sec. VI, Fig. 2), as DESIGN.md reads them.

    Nine generators: azimuths pi/4, 3pi/4, 5pi/4, 7pi/4 at elevations 0 and
    pi/3, plus v9 = (0, 0, 1). Cones 1-4 are the "low" cones (two azimuth
    edges at elevations 0 and pi/3), cones 5-8 the "high" ones (two edges at
    pi/3 and v9). Cone l and cone l + 4 face azimuth (l - 1) pi / 2: cone 1
    looks from +x (east), cone 2 from +y (north), and so on.
    """
    low, high = [], []
    for k in range(4):
        a1, a2 = -math.pi / 4 + k * math.pi / 2, math.pi / 4 + k * math.pi / 2
        e = math.pi / 3
        low.append(Cone(np.array([unit(a1, 0.0), unit(a2, 0.0), unit(a2, e), unit(a1, e)])))
        high.append(Cone(np.array([unit(a1, e), unit(a2, e), [0.0, 0.0, 1.0]])))
    return low + high


def classify(cones, directions):
    """Index of the first cone containing each direction (k, 3), or -1."""
    d = np.atleast_2d(directions)
    out = np.full(len(d), -1, dtype=np.int64)
    for idx in range(len(cones) - 1, -1, -1):
        out[cones[idx].contains(d)] = idx
    return out
