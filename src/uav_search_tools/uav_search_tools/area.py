"""``area``: a field from a map (GeoJSON, WGS84 lon/lat) as the region to search.

    area --geojson FIELD.geojson [--origin LAT,LON] [--grow M]

Prints the two parameters of the UAV model, for config/mission.yaml or a
parameter file loaded after it: ``estimator.region`` (the bounding box, whole
metres) and ``estimator.search_area`` (X_T as WKT), in the local ENU frame
about the origin (x east, y north, m; default origin: the south-west corner of
the field's bounding box). The GeoJSON holds a Polygon or MultiPolygon (holes
allowed), as a geometry, a Feature or a FeatureCollection (polygons united).

The conversion is equirectangular on the WGS84 ellipsoid about the origin
(phi0, lambda0): x = N(phi0) cos(phi0) (lambda - lambda0),
y = M(phi0) (phi - phi0), N and M the prime-vertical and meridian radii of
curvature. Against the exact local ENU frame (ECEF rotated to the origin's
tangent plane) a point d from the origin is off by at most
d^2 (tan|phi0| + 0.1) / R, R = 6371 km: 0.2 m at 1 km and 45 deg, 2.9 m at
3 km (tests/test_area.py). Every target must lie in X_T, so the field is grown
by that bound for its farthest vertex (``--grow`` to choose another margin):
the approximation only ever grows the region. Exit code 2 with a one-line
reason on bad input.
"""
import argparse
import json
import math
import sys

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon, shape

from uav_search_agent.model.area import area_problem

WGS84_A = 6378137.0                      # m, semi-major axis
WGS84_E2 = (1 / 298.257223563) * (2 - 1 / 298.257223563)
EARTH_RADIUS = 6371000.0                 # m, of the error bound
DIGITS = 2                               # WKT decimals (cm); the margin covers the rounding


def enu(lon, lat, origin):
    """Equirectangular (x east, y north) in m of WGS84 degrees about origin (lat0, lon0)."""
    lat0, lon0 = origin
    phi0 = math.radians(lat0)
    w = 1 - WGS84_E2 * math.sin(phi0) ** 2
    n, m = WGS84_A / math.sqrt(w), WGS84_A * (1 - WGS84_E2) / w ** 1.5
    return (n * math.cos(phi0) * np.radians(np.asarray(lon) - lon0), m * np.radians(np.asarray(lat) - lat0))


def error_bound(distance, lat0):
    """Largest offset from the exact local ENU frame of a point ``distance`` m from the origin, m."""
    return distance ** 2 * (abs(math.tan(math.radians(lat0))) + 0.1) / EARTH_RADIUS


def field_of(geojson):
    """The (Multi)Polygon of a GeoJSON object, in lon/lat degrees; ValueError if none."""
    kind = geojson.get("type") if isinstance(geojson, dict) else None
    if kind == "FeatureCollection":
        parts = [field_of(f) for f in geojson.get("features", [])]
        return shapely.union_all(parts) if parts else Polygon()
    if kind == "Feature":
        return field_of(geojson.get("geometry"))
    geom = shape(geojson) if kind else None
    if not isinstance(geom, (Polygon, MultiPolygon)):
        raise ValueError(f"not a Polygon or MultiPolygon (GeoJSON type {kind!r})")
    return geom


def local_area(field, origin, grow=None):
    """(region box, X_T, margin) of a lon/lat field in the ENU frame about ``origin``."""
    xy = shapely.transform(field, lambda c: np.column_stack(enu(c[:, 0], c[:, 1], origin)))
    if grow is None:
        farthest = float(np.max(np.hypot(*shapely.get_coordinates(xy).T)))
        grow = error_bound(farthest, origin[0]) + 10 ** -DIGITS
    area = xy.buffer(grow, join_style="mitre", mitre_limit=2.0) if grow > 0 else xy
    area = shapely.from_wkt(shapely.to_wkt(area, rounding_precision=DIGITS))
    x0, y0, x1, y1 = area.bounds
    return [math.floor(x0), math.floor(y0), math.ceil(x1), math.ceil(y1)], area, grow


def _origin(text, field):
    if text is None:
        lon0, lat0 = field.bounds[:2]
        return lat0, lon0
    try:
        lat, lon = (float(v) for v in text.split(","))
    except ValueError:
        raise ValueError(f"--origin must be LAT,LON in degrees, got {text!r}") from None
    if not (-85 <= lat <= 85 and -180 <= lon <= 180):
        raise ValueError(f"--origin {text}: latitude must be in [-85, 85], longitude in [-180, 180]")
    return lat, lon


def main(argv=None):
    ap = argparse.ArgumentParser(prog="area", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--geojson", required=True, help="the field: a GeoJSON file in WGS84 lon/lat")
    ap.add_argument("--origin", default=None, help="LAT,LON of the frame's origin (default: the field's SW corner)")
    ap.add_argument("--grow", type=float, default=None, help="margin added around the field, m (default: the "
                                                             "conversion's error bound)")
    args = ap.parse_args(argv)
    try:
        with open(args.geojson) as f:
            field = field_of(json.load(f))
        if field.is_empty or not field.is_valid:
            raise ValueError("the field is empty or not a valid polygon")
        origin = _origin(args.origin, field)
        region, area, grow = local_area(field, origin, args.grow)
        problem = area_problem(area.wkt, region)
        if problem:
            raise ValueError(f"the field in the local frame {problem}")
    except (OSError, ValueError, TypeError, KeyError, AttributeError, shapely.errors.GEOSException) as e:
        print(f"area: {args.geojson}: {e}", file=sys.stderr)
        return 2
    print(f"# local ENU frame about lat {origin[0]:.7f}, lon {origin[1]:.7f}; field grown by {grow:.2f} m; "
          f"area {area.area:.0f} m^2")
    print("estimator:")
    print(f"  region: {[float(v) for v in region]}")
    print(f"  search_area: \"{shapely.to_wkt(area, rounding_precision=DIGITS)}\"")
    return 0


if __name__ == "__main__":
    sys.exit(main())
