"""visualization_msgs/MarkerArray for RViz, in the frame ``map`` (ground z = 0).

Each agent draws what it knows (``estimate_markers``): the boundary of each
Xbar_{i,l} (one namespace per cone) and of each target set X_{i,j}, only while
someone subscribes. ``marker`` and ``clear_marker`` serve the world's scene
markers too (uav_search_world.ros_markers).
"""
import numpy as np
import shapely
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

FRAME = "map"
CONE_COLOURS = [(0.95, 0.75, 0.1), (0.9, 0.5, 0.1), (0.85, 0.3, 0.2), (0.7, 0.2, 0.5),
                (0.2, 0.6, 0.9), (0.1, 0.4, 0.8), (0.3, 0.8, 0.6), (0.2, 0.7, 0.3)]


def boundary_segments(geom):
    """(n, 2, 2) array of the edges of every ring of a (Multi)Polygon."""
    rings = []
    for poly in shapely.get_parts(geom):
        if poly.is_empty:
            continue
        for ring in [poly.exterior, *poly.interiors]:
            xy = np.asarray(ring.coords)
            rings.append(np.stack([xy[:-1], xy[1:]], axis=1))
    return np.concatenate(rings) if rings else np.zeros((0, 2, 2))


def marker(ns, mid, kind, stamp, rgba, scale=(1.0, 1.0, 1.0)):
    m = Marker(ns=ns, id=int(mid), type=kind, action=Marker.ADD)
    m.header.frame_id, m.header.stamp = FRAME, stamp
    m.pose.orientation.w = 1.0
    m.scale.x, m.scale.y, m.scale.z = (float(v) for v in scale)
    m.color = ColorRGBA(r=float(rgba[0]), g=float(rgba[1]), b=float(rgba[2]), a=float(rgba[3]))
    return m


def lines_marker(ns, mid, geom, stamp, rgba, width=0.6, z=0.2):
    """A LINE_LIST of the boundary of ``geom`` at height z."""
    m = marker(ns, mid, Marker.LINE_LIST, stamp, rgba, (width, 0, 0))
    seg = boundary_segments(geom).reshape(-1, 2)
    m.points = [Point(x=float(x), y=float(y), z=z) for x, y in seg]
    return m


def clear_marker(stamp):
    m = Marker(action=Marker.DELETEALL)
    m.header.frame_id, m.header.stamp = FRAME, stamp
    return m


def estimate_markers(uav_id, unexplored_sets, target_sets, stamp):
    """What UAV ``uav_id`` knows: Xbar_{i,l} per cone (ns uav<i>/unexplored_<l>),
    target sets (ns uav<i>/target_sets, id = target id)."""
    out = MarkerArray(markers=[clear_marker(stamp)])
    for l, geom in enumerate(unexplored_sets):
        r, g, b = CONE_COLOURS[l % len(CONE_COLOURS)]
        out.markers.append(lines_marker(f"uav{uav_id}/unexplored_{l + 1}", 0, geom, stamp, (r, g, b, 0.9),
                                        z=0.2 + 0.05 * l))
    for j, geom in sorted(target_sets.items()):
        out.markers.append(lines_marker(f"uav{uav_id}/target_sets", j, geom, stamp, (0.1, 0.8, 0.1, 1.0), 1.0, 0.6))
    return out
