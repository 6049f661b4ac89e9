"""Delta estimates (estimate_delta.py): in lockstep without loss every UAV's
sets after fusion are bit for bit those it gets with full estimates; a delta
over a gap is fused partially and stays sound; under the relay's loss and
delay the guarantee holds and the mirrors converge once the links recover;
the message form round-trips and its malformed variants are rejected."""
from dataclasses import replace

import numpy as np
import pytest
import shapely

from uav_search_agent.agent import AgentParams
from uav_search_agent.estimation.estimate_delta import DeltaSender, EstimateDelta, PieceDigests, SharingParams, full_delta
from uav_search_agent.estimation.estimator import EstimatorParams
from uav_search_agent.estimation.stream import EstimateStream
from uav_search_agent.protocol import wire
from uav_search_tools.runner import Mission, MissionParams, paper_scenario
from uav_search_world.link_faults import LinkFaultParams
from uav_search_world.truth import invariant_violations


def mission(seed, duration, full_every, link=LinkFaultParams()):
    agent = AgentParams(sharing=SharingParams(full_every=full_every))
    return Mission(paper_scenario(seed), MissionParams(duration=duration, agent=agent, link=link))


def same_sets(a, b):
    """Two estimators' sets are identical: every piece and every target set, exactly."""
    return (bool(np.all(shapely.equals_exact(a.unexplored.pieces, b.unexplored.pieces, 0.0)))
            and a.targets.keys() == b.targets.keys()
            and all(a.targets[j].equals_exact(b.targets[j], 0.0) for j in a.targets))


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_deltas_give_the_sets_of_full_estimates_bit_for_bit(seed):
    full, delta = mission(seed, 15.0, 1), mission(seed, 15.0, 20)
    for k in range(full.steps):
        full.step()
        delta.step()
        for i in full.agents:
            assert same_sets(full.agents[i].estimator, delta.agents[i].estimator), (seed, k, i)
    assert sum(a.stream.gaps for a in delta.agents.values()) == 0
    # the deltas were deltas: far fewer bytes than the full estimates
    assert sum(delta.estimate_bytes) < 0.5 * sum(full.estimate_bytes)


def test_a_delta_over_a_gap_fuses_only_its_pieces_and_is_a_superset():
    m = mission(4, 10.0, 20)
    for _ in range(m.steps):
        m.step()
    agent = m.agents[1]
    est = agent.estimate()
    sender = DeltaSender(SharingParams(full_every=50))
    sender.share(0, est, [2])
    est.unexplored.subtract([shapely.box(0, 0, 120, 120)] * len(est.unexplored))
    delta = sender.share(1, est, [2])
    assert delta.base == 0 and 0 < len(delta.index) < est.unexplored.pieces.size
    receiver = EstimateStream(EstimatorParams(), len(est.unexplored))
    got, complete = receiver.apply(1, delta)          # never heard the base: a gap
    assert not complete and receiver.gaps == 1 and 1 not in receiver.mirrors
    mine, theirs = got.unexplored.pieces, est.unexplored.pieces
    assert np.all(shapely.is_empty(theirs) | shapely.covers(mine, theirs))     # a superset, piece by piece
    assert np.all(shapely.equals_exact(mine.flat[delta.index], theirs.flat[delta.index], 0.0))
    assert got.targets == est.targets
    # fusing it keeps every true target: the invariant holds after the fusion
    other = m.agents[2]
    other.fuse(got)
    assert invariant_violations(2, other.estimator, m.scenario.targets) == []
    # a wrong digest is a gap too; the next full estimate repairs the mirror
    bad = replace(sender.share(2, est, [2]), digest=b"\0" * 16)
    assert receiver.apply(1, bad)[1] is False and receiver.gaps == 2
    assert receiver.apply(1, full_delta(3, est))[1] is True and receiver.complete(1, 3)


def test_full_every_and_new_neighbours_get_full_estimates():
    m = mission(5, 1.0, 20)
    m.step()
    est = m.agents[1].estimate()
    s = DeltaSender(SharingParams(full_every=4))
    bases = [s.share(k, est, [2] if k < 6 else [2, 3]).base for k in range(10)]
    # step 0 full (a new life), 4 and 8 full (every 4), 6 full (UAV 3 was never in range)
    assert bases == [None, 0, 1, 2, None, 4, None, 6, None, 8]
    assert DeltaSender(SharingParams(full_every=1)).share(3, est, [2]).full


def test_loss_and_delay_keep_the_guarantee_and_the_mirrors_converge():
    every = 10
    link = LinkFaultParams(loss=0.3, max_delay=2, duplication=0.1, seed=3)
    m = mission(6, 40.0, every, link)
    faulty = m.steps - 3 * every
    for k in range(m.steps):
        if k == faulty:               # the links recover: every copy from now on is delivered at once
            m.estimate_links.params = m.plan_links.params = LinkFaultParams()
        rec = m.step()
        assert rec["invariant_violations"] == 0
        for i, a in m.agents.items():
            assert invariant_violations(i, a.estimator, m.scenario.targets) == [], (k, i)
        if k == faulty - 1:
            assert sum(a.stream.gaps for a in m.agents.values()) > 0      # the faults did cut mirrors
    k = m.steps - 1
    in_range = m.last_neighbours
    assert any(in_range.values())
    for r, ns in in_range.items():
        for n in ns:
            mirror = m.agents[r].stream.mirrors.get(n)
            assert mirror is not None and mirror[0] == k, (r, n)
            assert np.all(shapely.equals_exact(mirror[1], m.last_shared[n].unexplored.pieces, 0.0)), (r, n)


def test_the_digest_is_that_of_the_wire_bytes():
    """Two equal sets, one rebuilt from its WKB, digest the same; a changed piece does not."""
    m = mission(7, 1.0, 20)
    m.step()
    pieces = m.agents[1].estimate().unexplored.pieces
    rebuilt = shapely.from_wkb(wire.encode_each(pieces))
    assert PieceDigests().state(pieces) == PieceDigests().state(rebuilt)
    changed = pieces.copy()
    changed[0, 0] = shapely.box(0, 0, 1, 1)
    assert PieceDigests().state(changed) != PieceDigests().state(pieces)


# --- the message -------------------------------------------------------------------------
def delta_of(m, base_step, index):
    est = m.agents[1].estimate()
    pieces = est.unexplored.pieces
    index = np.array(index)
    return EstimateDelta(step=5, targets=est.targets, base=base_step, index=index, pieces=pieces.flat[index],
                         digest=PieceDigests().state(pieces), shape=pieces.shape)


def decode(msg, m):
    return EstimateStream(m.agents[1].params.estimator, 8).decode(msg)


def test_a_delta_message_round_trips_and_its_malformed_variants_are_rejected():
    from uav_search_agent.ros.codec import MessageError
    from uav_search_agent.ros.codec import tiled_set_msg
    from uav_search_agent.ros.estimate_messages import estimate_msg
    m = mission(8, 3.0, 20)
    for _ in range(m.steps):
        m.step()
    pieces = m.agents[1].estimate().unexplored.pieces
    flat = pieces.ravel()
    ne = int(np.flatnonzero(~shapely.is_empty(flat))[0])              # a piece that is not empty
    index = sorted({ne, 37, 100, 287} | set(np.flatnonzero(shapely.is_empty(flat))[:1].tolist()))
    d = delta_of(m, 4, index)
    msg = estimate_msg(1, 5, d)
    assert not msg.full and msg.base_step == 4 and list(msg.pieces) == index and len(msg.state_digest) == 16
    back = decode(msg, m)
    assert back.base == 4 and list(back.index) == index and back.digest == d.digest
    assert np.all(shapely.equals_exact(back.pieces, d.pieces, 0.0))
    full = decode(estimate_msg(1, 5, m.agents[1].estimate()), m)
    assert full.full and np.all(shapely.equals_exact(full.pieces, pieces.ravel(), 0.0))

    def bad(change):
        bent = estimate_msg(1, 5, d)
        change(bent)
        with pytest.raises(MessageError) as exc:
            decode(bent, m)
        return str(exc.value)

    assert "outside [0, 287]" in bad(lambda b: setattr(b, "pieces", [0, 288]))
    assert "strictly increasing" in bad(lambda b: setattr(b, "pieces", [0, 0, 37, 100, 287]))
    assert "strictly increasing" in bad(lambda b: setattr(b, "pieces", [37, 0, 100, 287]))
    assert "pieces exceed 288" in bad(lambda b: setattr(b, "pieces", list(range(289))))
    assert "not before" in bad(lambda b: setattr(b, "base_step", 5))
    assert "state digest of 3 bytes" in bad(lambda b: setattr(b, "state_digest", [1, 2, 3]))
    assert "outside the tiles listed" in bad(lambda b: setattr(b, "pieces", [i for i in index if i != ne]))
    twice = tiled_set_msg(np.array([flat[ne], flat[ne]], dtype=object))
    assert f"two pieces of cone {ne // 36 + 1}" in bad(lambda b: b.unexplored_sets.__setitem__(ne // 36, twice))
    assert "a full estimate with" in bad(lambda b: setattr(b, "full", True))


def test_a_recording_with_another_tile_size_gives_the_sets_of_every_step(tmp_path):
    """The recording reader decodes with the estimator parameters the mission recorded
    (its MissionState), not a default: with 30 m tiles (the default is 50 m) every
    UAV's deltas rebuild its whole state at every step, as it shared it."""
    from rclpy.serialization import serialize_message
    from uav_search_agent.model.uav_model import uav_model
    from uav_search_agent.ros.estimate_messages import estimate_msg
    from uav_search_msgs.msg import MissionState
    from uav_search_tools import recording
    from uav_search_tools.mission_data import load
    from uav_search_world.ros.messages import metrics_msg, mission_state_msg, truth_msg
    agent = AgentParams(estimator=EstimatorParams(tile_size=30.0))
    m = Mission(paper_scenario(2), MissionParams(duration=3.0, agent=agent))
    ids, params = sorted(m.agents), m.agents[1].params
    assert params.estimator.tile_size != EstimatorParams().tile_size
    store, bag = recording.typestore(), str(tmp_path / "bag")
    writer = recording.open_writer(bag)
    conns = {t: writer.add_connection(t, ty, typestore=store) for t, ty in recording.mission_topics(ids, markers=False)}

    def write(topic, msg, k):
        writer.write(conns[topic], k, bytes(serialize_message(msg)))

    write("/world/mission", mission_state_msg(MissionState.RUNNING, "running", 0, m.steps, ids, params.estimator.region,
                                              uav_model(params), "test", "lockstep", m.period), 0)
    senders, unions = {i: DeltaSender(SharingParams(full_every=4)) for i in ids}, {}
    for k in range(m.steps):
        write("/world/ground_truth", truth_msg(k, m.scenario, dict(m.world.states)), k)
        write("/world/metrics", metrics_msg(m.step()), k)
        for i in ids:
            delta = senders[i].share(k, m.last_shared[i], [n for n in ids if n != i])
            assert k % 4 == 0 or not delta.full
            write(f"/uav{i}/outbox/estimate", estimate_msg(i, k, delta), k)
            unions[k, i] = [shapely.union_all(row) for row in m.last_shared[i].unexplored.pieces]
    writer.close()
    data = load(bag)
    assert sorted(data.sets) == list(range(m.steps)) and all(sorted(data.sets[k]) == ids for k in data.sets)
    for (k, i), want in unions.items():
        assert all(got.equals(w) for got, w in zip(data.sets[k][i]["unexplored"], want)), (k, i)
