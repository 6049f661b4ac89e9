"""visualization_msgs/MarkerArray of the scene for RViz, frame ``map``: obstacles
(CUBE), targets (SPHERE), UAVs (ARROW), their FoV footprints (LINE_STRIP) and
the boundary of the search area X_T, holes included (LINE_LIST).
The world publishes it only while someone subscribes."""
import math

import numpy as np
from geometry_msgs.msg import Point
from visualization_msgs.msg import Marker, MarkerArray

from uav_search_agent.ros.markers import clear_marker, lines_marker, marker


def world_markers(obstacles, targets, states, footprints, stamp, area=None):
    """Scene: obstacles (CUBE), targets (SPHERE), UAVs (ARROW), footprints (LINE_STRIP),
    the boundary of ``area`` (X_T, a shapely polygon) if given."""
    out = MarkerArray(markers=[clear_marker(stamp)])
    if area is not None:
        out.markers.append(lines_marker("search_area", 0, area, stamp, (0.1, 0.3, 0.9, 1.0), width=1.0, z=0.1))
    for k, (x0, y0, x1, y1, h) in enumerate(obstacles):
        m = marker("obstacles", k, Marker.CUBE, stamp, (0.55, 0.55, 0.55, 0.8), (x1 - x0, y1 - y0, h))
        m.pose.position.x, m.pose.position.y, m.pose.position.z = (x0 + x1) / 2, (y0 + y1) / 2, h / 2
        out.markers.append(m)
    for tid, x, y in targets:
        m = marker("targets", tid, Marker.SPHERE, stamp, (0.05, 0.05, 0.05, 1.0), (4, 4, 4))
        m.pose.position.x, m.pose.position.y, m.pose.position.z = float(x), float(y), 2.0
        out.markers.append(m)
    for i, s in sorted(states.items()):
        m = marker("uavs", i, Marker.ARROW, stamp, (0.9, 0.1, 0.1, 1.0), (20, 4, 4))
        m.pose.position.x, m.pose.position.y, m.pose.position.z = s.x, s.y, s.z
        m.pose.orientation.z, m.pose.orientation.w = math.sin(s.heading / 2), math.cos(s.heading / 2)
        out.markers.append(m)
        f = marker("footprints", i, Marker.LINE_STRIP, stamp, (0.9, 0.1, 0.1, 0.9), (0.8, 0, 0))
        xy = np.asarray(footprints[i].exterior.coords)
        f.points = [Point(x=float(x), y=float(y), z=0.3) for x, y in xy]
        out.markers.append(f)
    return out
