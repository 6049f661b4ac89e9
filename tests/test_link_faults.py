"""The relay's seeded fault model (uav_search_world.link_faults)."""
import math

import pytest

from uav_search_world.link_faults import FaultyLinks, LinkFaultParams


def run(params, steps=200, senders=(1, 2, 3), fleet=(1, 2, 3, 4), kind="estimate", order=None):
    """Each sender sends (sender, step) to every other UAV each step; returns {step: due list}."""
    links = FaultyLinks(params)
    got = {}
    for k in range(steps):
        for s in (order(k, senders) if order else senders):
            links.submit(k, s, [r for r in fleet if r != s], (s, k), kind=kind)
        got[k] = links.due(k)
    got[steps] = links.due(steps + params.max_delay)
    return got, links


def per_link(got):
    out = {}
    for step, items in got.items():
        for receiver, sender, item in items:
            out.setdefault((sender, receiver), []).append((step, item))
    return out


def test_zero_faults_deliver_everything_now_in_submission_order():
    links = FaultyLinks(LinkFaultParams(seed=5))
    links.submit(0, 2, [1, 3], "a")
    links.submit(0, 1, [3, 2], "b", kind="plan")
    assert links.due(0) == [(1, 2, "a"), (3, 2, "a"), (3, 1, "b"), (2, 1, "b")]
    assert links.due(1) == [] and links.pending() == 0
    assert links.counts == {"submitted": 4, "lost": 0, "duplicated": 0, "delivered": 4}


def test_same_seed_same_faults_other_seed_other_faults():
    p = LinkFaultParams(loss=0.2, max_delay=3, duplication=0.1, seed=11)
    assert run(p)[0] == run(p)[0]
    assert run(p)[0] != run(LinkFaultParams(loss=0.2, max_delay=3, duplication=0.1, seed=12))[0]


def test_a_links_faults_do_not_depend_on_other_links_traffic():
    p = LinkFaultParams(loss=0.3, max_delay=2, duplication=0.2, seed=3)
    ref = per_link(run(p)[0])
    shuffled = per_link(run(p, order=lambda k, s: s[k % 3:] + s[:k % 3])[0])
    assert shuffled == ref
    alone = per_link(run(p, senders=(2,))[0])
    assert all(alone[link] == ref[link] for link in alone)


def test_kinds_draw_independently():
    p = LinkFaultParams(loss=0.5, seed=3)
    a = per_link(run(p, kind="estimate")[0])
    b = per_link(run(p, kind="plan")[0])
    assert a != b


@pytest.mark.parametrize("loss", [0.1, 0.3])
def test_loss_rate_is_close_to_the_parameter(loss):
    _, links = run(LinkFaultParams(loss=loss, seed=1), steps=1000)
    n = links.counts["submitted"]
    assert n == 1000 * 3 * 3
    # 5 standard deviations of a binomial proportion
    assert abs(links.counts["lost"] / n - loss) < 5 * math.sqrt(loss * (1 - loss) / n)
    assert links.counts["delivered"] == n - links.counts["lost"]


def test_delays_stay_within_bounds_and_cover_them():
    p = LinkFaultParams(max_delay=4, seed=2)
    got, links = run(p, steps=300)
    delays = [step - item[1] for step, items in got.items() if step < 300 for _, _, item in items]
    assert min(delays) == 0 and max(delays) == 4
    assert set(delays) == {0, 1, 2, 3, 4}
    assert links.counts["lost"] == 0 and links.pending() == 0
    assert links.counts["delivered"] == 300 * 9


def test_delays_reorder_unless_fifo():
    def overtakes(reorder):
        links = per_link(run(LinkFaultParams(max_delay=4, reorder=reorder, seed=4))[0])
        return sum(b[1][1] < a[1][1] for seq in links.values() for a, b in zip(seq, seq[1:]))
    assert overtakes(True) > 0
    assert overtakes(False) == 0


def test_duplication_rate_and_copies():
    p = LinkFaultParams(duplication=0.25, seed=9)
    got, links = run(p, steps=1000)
    n = links.counts["submitted"]
    assert abs(links.counts["duplicated"] / n - 0.25) < 5 * math.sqrt(0.25 * 0.75 / n)
    assert links.counts["delivered"] == n + links.counts["duplicated"]
    copies = {}
    for items in got.values():
        for receiver, sender, item in items:
            copies[(receiver, sender, item)] = copies.get((receiver, sender, item), 0) + 1
    assert set(copies.values()) == {1, 2}
    assert sum(c == 2 for c in copies.values()) == links.counts["duplicated"]


def test_nothing_is_delivered_early():
    links = FaultyLinks(LinkFaultParams(max_delay=3, seed=0))
    links.submit(10, 1, [2], "x")
    assert sum(len(links.due(k)) for k in range(10)) == 0
    assert sum(len(links.due(k)) for k in range(10, 14)) == 1


@pytest.mark.parametrize("field, value", [("loss", 1.0), ("loss", -0.1), ("loss", math.nan), ("loss", "0.1"),
                                          ("duplication", 1.0), ("duplication", True), ("max_delay", -1),
                                          ("max_delay", 1.5), ("max_delay", 10**6), ("reorder", 1),
                                          ("seed", -1), ("seed", 1.0)])
def test_bad_parameters_are_rejected_with_their_name(field, value):
    with pytest.raises(ValueError, match=f"link.{field} "):
        FaultyLinks(LinkFaultParams(**{field: value}))


@pytest.mark.parametrize("args", [(-1, 1, [2]), (0, -1, [2]), (0, 1, [-2]), (0.5, 1, [2]), (0, "1", [2])])
def test_bad_submissions_are_rejected(args):
    links = FaultyLinks(LinkFaultParams(loss=0.1))
    with pytest.raises(ValueError, match="link_faults"):
        links.submit(*args, item="x")
    assert links.pending() == 0 and links.counts["submitted"] == 0
