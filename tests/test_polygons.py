"""The polygon-set codec, the outer simplification and the tiled sets."""
import math
import struct

import numpy as np
import pytest
import shapely
from shapely.geometry import Point, Polygon, box

from uav_search_agent.model.polygons import outer_simplify, summary, vertex_count
from uav_search_agent.protocol.message_bounds import MessageBounds
from uav_search_agent.protocol.wire import PolygonSetError, decode as from_wkb, encode as to_wkb
from uav_search_agent.model.tiles import TiledSets, Tiling
from helpers import tiled

REGION = (0.0, 0.0, 300.0, 300.0)


def carved(seed, n=30):
    rng = np.random.default_rng(seed)
    s = box(*REGION)
    for _ in range(n):
        c, a = rng.uniform(0, 300, 2), rng.uniform(0, 2 * math.pi)
        rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
        s = s.difference(Polygon(np.array([[0, -38], [0, 38], [100, 54], [100, -54]]) @ rot.T + c))
    return s


def test_wkb_round_trip_is_exact():
    s = carved(1, 12)
    back = from_wkb(to_wkb(s), REGION)
    assert back.equals_exact(s, 0.0)
    assert from_wkb(b"").is_empty and to_wkb(Polygon()) == b""


@pytest.mark.parametrize("payload, reason", [
    (b"\x01\x02\x03", "undecodable"),
    (to_wkb(box(0, 0, 10, 10))[:-7], "undecodable"),
    (shapely.to_wkb(Point(1, 2)), "expected Polygon"),
    (shapely.to_wkb(Polygon([(0, 0), (10, 10), (10, 0), (0, 10)])), "invalid polygon"),
    (shapely.to_wkb(box(-50, 0, 10, 10)), "outside the region"),
    (b"\x00" * (MessageBounds().max_message_bytes + 1), "exceeds"),
])
def test_malformed_payloads_are_rejected_with_a_reason(payload, reason):
    with pytest.raises(PolygonSetError, match=reason):
        from_wkb(payload, REGION)


def test_non_finite_coordinates_are_rejected():
    wkb = bytearray(to_wkb(box(0, 0, 10, 10)))
    wkb[-16:-8] = struct.pack("<d", float("nan"))
    with pytest.raises(PolygonSetError, match="non-finite|invalid|undecodable"):
        from_wkb(bytes(wkb), REGION)


def test_outer_simplify_only_grows():
    # a 100 m x 50 m box whose top edge is a 0.1 m sawtooth of 400 teeth
    xs = np.linspace(0, 100, 801)
    top = [(x, 50.0 + 0.1 * (k % 2)) for k, x in enumerate(xs)]
    s = Polygon([(0, 0), (100, 0)] + top[::-1])
    out = outer_simplify(s, 100, 0.25)
    assert out.covers(s)
    assert vertex_count(out) < 100 < vertex_count(s)
    assert out.area - s.area < 3 * 0.25 * s.length
    assert outer_simplify(s, 10000, 0.25) is s            # under the cap: untouched


def test_tiled_sets_equal_the_plain_operations():
    tiling = Tiling(REGION, 50.0)
    a_plain, b_plain = carved(3, 15), carved(4, 15)
    a = tiled(tiling, [a_plain])
    b = tiled(tiling, [b_plain])
    assert a.areas()[0] == pytest.approx(a_plain.area, rel=1e-9)
    cut = Polygon([(120, 30), (260, 80), (150, 210)])
    a.subtract([cut])
    assert a.areas()[0] == pytest.approx(a_plain.difference(cut).area, rel=1e-9)
    a.intersect(b)
    expected = a_plain.difference(cut).intersection(b_plain)
    assert a.areas()[0] == pytest.approx(expected.area, rel=1e-9)
    assert a.set_of(0).symmetric_difference(expected).area < 1e-6
    # encoding round trip keeps every piece bit for bit
    back = tiled(tiling, [from_wkb(to_wkb(a.set_of(0)), REGION)])
    assert np.all(shapely.equals_exact(back.pieces, a.pieces, 0.0))
    area, n, bounds = summary(a.set_of(0))
    assert area == pytest.approx(expected.area) and n == a.vertex_count(0)


def test_union_area_cache_gives_the_uncached_value():
    tiling = Tiling(REGION, 50.0)
    sets = tiled(tiling, [carved(5, 10), carved(6, 10), box(*REGION)])
    cache = {}
    assert sets.union_area(cache) == pytest.approx(box(*REGION).area)
    sets.pieces[2] = tiled(tiling, [carved(7, 10)]).pieces[0]
    expected = shapely.union_all([carved(5, 10), carved(6, 10), carved(7, 10)]).area
    assert sets.union_area(cache) == pytest.approx(expected, rel=1e-9)
    assert sets.union_area() == pytest.approx(expected, rel=1e-9)


def test_set_codecs_give_back_the_pieces_sent_with_and_without_their_caches():
    """The sender's encoder gives the uncached bytes; the receivers' decoder (member
    cache, home tiles, a tiny capacity that forces evictions) rebuilds exactly the
    sender's pieces, step after step."""
    from uav_search_agent.estimation.estimator import Estimate
    from uav_search_agent.estimation.estimator import EstimatorParams
    from uav_search_agent.estimation.stream import EstimateStream
    from uav_search_agent.protocol.wire import SetDecoder
    from uav_search_agent.ros.codec import SetEncoder, tiled_set_msg
    from uav_search_agent.ros.estimate_messages import estimate_msg
    tiling = Tiling(REGION, 50.0)
    encoder = SetEncoder()
    cached, tiny = SetDecoder(REGION, tiling), SetDecoder(REGION, tiling, capacity=5, set_capacity=1)
    twins = tiled(tiling, [carved(8, 10)] * 2)       # equal pieces, distinct objects
    assert encoder.messages(twins.pieces) == [tiled_set_msg(row) for row in twins.pieces]
    sets = tiled(tiling, [carved(8, 10), carved(9, 10)])
    target_sets = [box(5, 5, 9, 9)] * 2 + [box(5, 6, 8, 9)]          # the set object is kept, then changed
    previous = None
    for k, cut in enumerate([box(10, 10, 70, 90), Polygon([(120, 30), (260, 80), (150, 210)]), box(0, 0, 300, 20)]):
        sets.subtract([cut, None])
        msg = estimate_msg(1, k, Estimate(targets={3: box(*target_sets[k].bounds)}, unexplored=sets))
        encoded = estimate_msg(1, k, Estimate(targets={3: target_sets[k]}, unexplored=sets), encoder=encoder)
        assert encoded == msg
        assert (encoded.targets[0].set is previous) == (k == 1)       # remembered while the set is the same
        previous = encoded.targets[0].set
        for decoder in (cached, tiny, SetDecoder(REGION, tiling)):
            stream = EstimateStream(EstimatorParams(region=REGION), 2, tiling=tiling)
            stream.decoder = decoder
            back, whole = stream.receive(1, msg)
            assert whole
            assert np.all(shapely.equals_exact(back.unexplored.pieces, sets.pieces, 0.0))
            assert back.targets[3].equals_exact(target_sets[k], 0.0)


def test_a_member_alone_in_its_tile_and_a_cut_member_share_the_tile():
    tiling = Tiling(REGION, 50.0)
    parts = np.array([box(10, 10, 20, 20), box(30, 30, 80, 80)], dtype=object)
    s = shapely.union_all(parts)
    sets = TiledSets.from_members(tiling, [parts])
    assert sets.areas()[0] == pytest.approx(s.area)
    assert sets.set_of(0).symmetric_difference(s).area < 1e-9
