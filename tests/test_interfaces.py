"""uav_search_msgs: every type crosses between two rclpy nodes intact; the
interfaces are found the way `ros2 topic echo` finds them; polygon sets
survive the encoding and malformed ones are rejected."""
import array
import importlib

import numpy as np
import pytest
import shapely
from shapely.geometry import box

from helpers import spin_until
from uav_search_agent.protocol.wire import MessageError, SetDecoder
from uav_search_agent.ros import estimate_messages

MSG_TYPES = ["PolygonSet", "UavState", "ControlCommand", "PlannedInputs", "Detection", "Observation",
             "TargetEstimate", "SharedEstimate", "CommunicationGraph", "Obstacle", "TargetTruth", "GroundTruth",
             "MissionMetrics"]


def sample(name):
    """A message of each type with non-default content."""
    from uav_search_agent.model.dynamics import UavState
    from uav_search_agent.ros import codec as mcodec
    from uav_search_agent.ros import messages as mc
    import uav_search_msgs.msg as m
    s = UavState(10.5, -3.25, 100.0, heading=0.7, yaw_rate=0.1, yaw_rate_derivative=-0.05)
    poly = shapely.union_all([box(0, 0, 10, 10), box(20, 20, 30, 35)])
    if name == "PolygonSet":
        return mcodec.polygon_set_msg(poly)
    if name == "UavState":
        return mc.state_msg(3, 42, s)
    if name == "ControlCommand":
        return mc.control_msg(3, 42, -0.125)
    if name == "PlannedInputs":
        return mc.plan_msg(3, 42, s, [0.15, -0.075])
    if name == "Detection":
        return m.Detection(target_id=7, measurement=[1.5, 2.5], box=[-3.5, -2.5, 6.5, 7.5])
    if name == "Observation":
        from uav_search_world.world import Observation
        import numpy as np
        o = Observation(3, 42, s, np.zeros((4, 2)), {7: (1.5, 2.5)})
        from uav_search_world.ros.messages import observation_msg
        return observation_msg(o, [1, 4], box(0, 0, 5, 5), (5.0, 5.0))
    if name == "TargetEstimate":
        return m.TargetEstimate(target_id=9, set=mcodec.polygon_set_msg(poly))
    if name == "SharedEstimate":
        from uav_search_agent.estimation.estimator import Estimate
        from uav_search_agent.model.tiles import TiledSets, Tiling
        t = TiledSets.full(Tiling((0, 0, 300, 300), 50.0), 8)
        t.subtract([box(40, 40, 120, 90)] * 8)
        return estimate_messages.estimate_msg(3, 42, Estimate({9: box(1, 1, 4, 4)}, t))
    if name == "CommunicationGraph":
        return m.CommunicationGraph(step=42, uav_ids=[1, 2, 3], edge_a=[1], edge_b=[3], distance=[150.0])
    if name == "Obstacle":
        return m.Obstacle(footprint=[1.0, 2.0, 41.0, 52.0], height=85.0)
    if name == "TargetTruth":
        t = m.TargetTruth(target_id=4, detectable_cones=[True, False] * 4)
        t.position.x = 12.0
        return t
    if name == "GroundTruth":
        return m.GroundTruth(step=42, obstacles=[sample("Obstacle")], targets=[sample("TargetTruth")],
                             uavs=[sample("UavState")])
    if name == "MissionMetrics":
        return m.MissionMetrics(step=42, time=21.0, unexplored_area=8.5e4, unexplored_area_per_cone=[1.0] * 8,
                                targets_detected=3, invariant_violations=0)
    raise KeyError(name)


@pytest.mark.parametrize("name", MSG_TYPES)
def test_every_message_type_crosses_between_two_nodes(ros_context, name):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    cls = getattr(importlib.import_module("uav_search_msgs.msg"), name)
    a = rclpy.create_node("sender", context=ros_context)
    b = rclpy.create_node("receiver", context=ros_context)
    got = []
    b.create_subscription(cls, "roundtrip", got.append, 10)
    pub = a.create_publisher(cls, "roundtrip", 10)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(a)
    ex.add_node(b)
    spin_until(ex, lambda: pub.get_subscription_count() > 0)
    sent = sample(name)
    pub.publish(sent)
    spin_until(ex, lambda: bool(got))
    assert got[0] == sent
    ex.shutdown()
    a.destroy_node()
    b.destroy_node()


def _collection(*geoms):
    return array.array("B", shapely.to_wkb(shapely.geometrycollections(list(geoms)), flavor="iso"))


def _with_nan():
    """A collection of one square whose second vertex has y = NaN (ring closed)."""
    wkb = _collection(box(0, 0, 1, 1))
    wkb[46:54] = array.array("B", np.array([np.nan], "<f8").tobytes())    # 9 + 9 + 4 + 16 + 8
    return wkb


def test_polygon_set_round_trip_through_the_encoding():
    poly = shapely.union_all([box(0, 0, 10, 10), box(20, 20, 30, 35)])
    back = SetDecoder((0, 0, 300, 300)).geometry(sample("PolygonSet"))
    assert back.equals_exact(poly, 0.0)
    msg = sample("PolygonSet")
    assert msg.area == pytest.approx(250.0) and msg.vertex_count == 8 and list(msg.bounds) == [0, 0, 30, 35]


@pytest.mark.parametrize("corrupt, reason", [
    (lambda m: setattr(m, "wkb", array.array("B", b"\x01\x03\x00\x00")), "undecodable"),
    (lambda m: setattr(m, "area", m.area + 1.0), "disagree"),
    (lambda m: setattr(m, "vertex_count", 3), "disagree"),
    (lambda m: setattr(m, "wkb", array.array("B", shapely.to_wkb(shapely.Point(0, 0)))), "expected Polygon"),
    (lambda m: m.wkb.extend(b"\x00"), "trailing"),
    (lambda m: setattr(m, "wkb", array.array("B", b"\x07" + bytes(m.wkb)[1:])), "byte-order"),
    (lambda m: setattr(m, "wkb", _collection(shapely.Point(0, 0))), "polygonal members"),
    (lambda m: setattr(m, "wkb", _collection(box(0, 0, 1, 1))[:-8]), "truncated"),
    (lambda m: setattr(m, "wkb", _collection(shapely.Polygon([(0, 0), (2, 2), (2, 0), (0, 2)]))), "invalid"),
    (lambda m: setattr(m, "wkb", _with_nan()), "non-finite"),
    (lambda m: setattr(m, "wkb", _collection(box(0, 0, 400, 10))), "outside the region"),
])
def test_malformed_polygon_payload_is_rejected(corrupt, reason):
    """Through the decoder every receiver uses (the tiled form: a collection of members)."""
    msg = sample("PolygonSet")
    corrupt(msg)
    with pytest.raises(MessageError, match=reason):
        SetDecoder((0, 0, 300, 300)).geometry(msg)


def test_the_decoder_holds_sets_to_the_configured_bounds():
    """bounds.max_set_vertices and bounds.max_message_bytes, as configured: a set at
    the bound is accepted, one vertex or one byte over it rejected with the reason."""
    from uav_search_agent.protocol.message_bounds import MessageBounds
    msg = sample("PolygonSet")                      # 8 vertices in two members
    size = len(msg.wkb)
    for bounds, accepted in ((MessageBounds(max_set_vertices=8), True), (MessageBounds(max_message_bytes=size), True),
                             (MessageBounds(max_set_vertices=7), False), (MessageBounds(max_message_bytes=size - 1), False)):
        decoder = SetDecoder((0, 0, 300, 300), bounds=bounds)
        if accepted:
            assert decoder.geometry(msg).area == pytest.approx(250.0)
            continue
        with pytest.raises(MessageError, match="8 vertices exceed bounds.max_set_vertices 7" if bounds.max_set_vertices == 7
                           else f"payload of {size} bytes exceeds bounds.max_message_bytes {size - 1}"):
            decoder.geometry(msg)


def test_an_estimate_over_the_configured_vertex_bound_is_rejected_by_the_stream():
    """The stream decodes with the receiver's MessageBounds: the same estimate is
    accepted within bounds.max_set_vertices and rejected over it."""
    from uav_search_agent.estimation.estimator import EstimatorParams
    from uav_search_agent.estimation.stream import EstimateStream
    from uav_search_agent.model.polygons import vertex_count
    from uav_search_agent.protocol.message_bounds import MessageBounds
    msg = sample("SharedEstimate")
    most = max(s.vertex_count for s in msg.unexplored_sets)
    assert most > 4 and vertex_count(box(1, 1, 4, 4)) == 4
    est, whole = EstimateStream(EstimatorParams(), 8, MessageBounds(max_set_vertices=most)).receive(3, msg)
    assert whole and sorted(est.targets) == [9]
    with pytest.raises(MessageError, match=f"{most} vertices exceed bounds.max_set_vertices {most - 1}"):
        EstimateStream(EstimatorParams(), 8, MessageBounds(max_set_vertices=most - 1)).receive(3, msg)


def _round_trip_by_name(cls, sent):
    """``sent`` (built by the project's own builders) serialised with its type support
    and read back with the class found by name: same type, every field equal, and
    ``sent`` differs from a default message, so that equality says something."""
    from rclpy.serialization import deserialize_message, serialize_message
    assert type(sent) is cls, f"{type(sent).__module__}.{type(sent).__name__} is not {cls}"
    back = deserialize_message(serialize_message(sent), cls)
    fields = list(cls.get_fields_and_field_types())
    assert not all(_same(getattr(sent, f), getattr(cls(), f)) for f in fields), "the sample is a default message"
    for f in fields:
        assert _same(getattr(back, f), getattr(sent, f)), f


def _same(a, b):
    if isinstance(a, (np.ndarray, array.array)) or isinstance(b, (np.ndarray, array.array)):
        return np.array_equal(np.asarray(a), np.asarray(b))
    return a == b


def test_interfaces_are_in_the_ament_index_and_import_by_name():
    from ament_index_python import get_resource, get_resources
    assert "uav_search_msgs" in get_resources("packages")
    content, _ = get_resource("rosidl_interfaces", "uav_search_msgs")
    listed = {line.split(";")[0] for line in content.splitlines()}
    for name in MSG_TYPES:
        assert f"msg/{name}.msg" in listed or f"msg/{name}.idl" in listed
        # what `ros2 topic echo` does with "uav_search_msgs/msg/<Name>"
        pkg, kind, typ = f"uav_search_msgs/msg/{name}".split("/")
        cls = getattr(importlib.import_module(f"{pkg}.{kind}"), typ)
        cls.__import_type_support__()              # what a subscriber created from the name does
        assert cls._TYPE_SUPPORT is not None
        _round_trip_by_name(cls, sample(name))
    for pkg in ("uav_search_agent", "uav_search_world", "uav_search_tools"):
        assert pkg in get_resources("packages")
