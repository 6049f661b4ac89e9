"""The region to search, X_T: a polygon (convex or not, with holes for ground
not to be searched) inside the bounding box ``estimator.region``, in the
local ENU frame (x east, y north, metres). Empty ``search_area``: the box.

Every target lies in X_T (Sec. II), so clipping a set to X_T is exact: it
never removes a point where a target may be.
"""
import shapely
from shapely.geometry import MultiPolygon, Polygon, box

MAX_AREA_VERTICES = 10000        # vertices of X_T, all rings, closing points excluded


def search_area(estimator):
    """X_T of an EstimatorParams: a shapely Polygon or MultiPolygon."""
    return area_geometry(estimator.search_area, estimator.region)


def area_geometry(wkt, region):
    """X_T of a ``search_area`` WKT ("" = the box ``region``)."""
    return shapely.from_wkt(wkt) if wkt else box(*region)


def area_problem(wkt, region):
    """Why ``wkt`` is not a usable X_T inside the box ``region`` (one line), or None."""
    try:
        geom = shapely.from_wkt(wkt)
    except (shapely.errors.GEOSException, ValueError, TypeError) as e:
        return f"is not WKT ({str(e).splitlines()[0]})"
    if not isinstance(geom, (Polygon, MultiPolygon)):
        return f"must be a POLYGON or MULTIPOLYGON, got a {geom.geom_type}"
    if geom.is_empty:
        return "has no area"
    if not geom.is_valid:
        return f"is not a valid polygon ({shapely.is_valid_reason(geom)})"
    if not geom.area > 0:
        return "has no area"
    vertices = int(shapely.get_num_coordinates(geom)) - sum(1 + len(p.interiors) for p in shapely.get_parts(geom))
    if vertices > MAX_AREA_VERTICES:
        return f"has {vertices} vertices, more than {MAX_AREA_VERTICES}"
    if not box(*region).covers(geom):
        return f"is not inside estimator.region {list(region)} (bounds {[round(v, 3) for v in geom.bounds]})"
    return None
