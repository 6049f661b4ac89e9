"""The region to search, X_T: a polygon (convex or not, with holes for ground
not to be searched) inside the bounding box ``estimator.region``, in the
local ENU frame (x east, y north, metres). Empty ``search_area``: the box.
"""
import shapely
from shapely.geometry import box


def search_area(estimator):
    """X_T of an EstimatorParams: a shapely Polygon or MultiPolygon."""
    if not estimator.search_area:
        return box(*estimator.region)
    return shapely.from_wkt(estimator.search_area)
