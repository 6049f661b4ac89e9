"""Negative controls of the guarantee's checkers: the online monitor
(uav_search_world.truth) and the independent ``verify`` reading sets.jsonl
each report a removed unexplored piece around a true target for a cone from
which it is detectable (DESIGN.md invariant), and stay silent when the piece
covers no target or the cone is not detectable there. Also the Fig. 5 metric
groups of truth.fig5_metrics on a hand-made estimate."""
import json

import numpy as np
import pytest
import shapely
from shapely.geometry import box

from uav_search_agent.estimation.estimator import Estimate
from uav_search_agent.model.polygons import EMPTY
from uav_search_agent.model.tiles import TiledSets, Tiling
from uav_search_world.truth import fig5_metrics, invariant_violations, step_metrics
from helpers import tiled

SEED = 1


@pytest.fixture(scope="module")
def scenario():
    from uav_search_tools.runner import paper_scenario
    return paper_scenario(SEED)


def mixed_target(scenario, among=None):
    """A true target (with an id in ``among``, if given) with both detectable and
    non-detectable cones, and these cones (1-based lists)."""
    t = next(t for t in scenario.targets if 0 < sum(t.detectable_cones) < len(t.detectable_cones)
             and (among is None or t.target_id in among))
    ok = [l + 1 for l, d in enumerate(t.detectable_cones) if d]
    not_ok = [l + 1 for l, d in enumerate(t.detectable_cones) if not d]
    return t, ok, not_ok


def fresh_estimate(region):
    """Nothing explored, nothing listed: every target is in every Xbar_l."""
    return Estimate(targets={}, unexplored=TiledSets.full(Tiling(region, 50.0), 8))


def far_from_targets(scenario, size=10.0):
    """A size x size square at least 20 m from every true target."""
    pts = np.array([(t.x, t.y) for t in scenario.targets])
    for x in np.arange(0, 300 - size, 5.0):
        for y in np.arange(0, 300 - size, 5.0):
            c = np.array([x + size / 2, y + size / 2])
            if np.min(np.abs(pts - c).max(axis=1)) > size / 2 + 20:
                return box(x, y, x + size, y + size)
    raise AssertionError("no square away from the targets")


# --- the online monitor (truth.py) ------------------------------------------------------

def test_untouched_estimate_has_no_violation(scenario):
    est = fresh_estimate(scenario.params.region)
    assert invariant_violations(3, est, scenario.targets) == []
    assert step_metrics(0, 0.5, [est], [3], scenario.targets)["invariant_violations"] == 0


def test_monitor_reports_a_removed_tile_piece_around_a_target_for_a_detectable_cone(scenario):
    t, ok, _ = mixed_target(scenario)
    est = fresh_estimate(scenario.params.region)
    cone = ok[0]
    tile = est.unexplored.tiling.overlapping((t.x, t.y, t.x, t.y))
    est.unexplored.pieces[cone - 1, tile] = EMPTY                 # the piece(s) holding the target
    got = invariant_violations(3, est, scenario.targets)
    assert [(v.uav_id, v.target_id) for v in got] == [(3, t.target_id)]
    assert got[0].reason == f"unlisted target outside Xbar_l for cones [{cone}]"
    assert step_metrics(0, 0.5, [fresh_estimate(scenario.params.region), est], [1, 3],
                        scenario.targets)["invariant_violations"] == 1


def test_monitor_lists_every_detectable_cone_whose_set_lost_the_target(scenario):
    t, ok, not_ok = mixed_target(scenario)
    est = fresh_estimate(scenario.params.region)
    hole = box(t.x - 1.0, t.y - 1.0, t.x + 1.0, t.y + 1.0)
    est.unexplored.subtract([hole] * 8)                           # every cone, detectable or not
    got = invariant_violations(2, est, scenario.targets)
    assert len(got) == 1 and got[0].target_id == t.target_id
    assert got[0].reason == f"unlisted target outside Xbar_l for cones {ok}"
    assert not set(not_ok) & set(ok)


def test_monitor_is_silent_for_a_removed_piece_covering_no_target(scenario):
    est = fresh_estimate(scenario.params.region)
    est.unexplored.subtract([far_from_targets(scenario)] * 8)
    assert est.unexplored.areas().sum() < 8 * 90000               # something was removed
    assert invariant_violations(1, est, scenario.targets) == []


def test_monitor_is_silent_for_a_removed_cone_not_detectable_at_the_target(scenario):
    t, _, not_ok = mixed_target(scenario)
    est = fresh_estimate(scenario.params.region)
    hole = box(t.x - 1.0, t.y - 1.0, t.x + 1.0, t.y + 1.0)
    est.unexplored.subtract([hole if l + 1 in not_ok else None for l in range(8)])
    assert not est.unexplored.covers(not_ok[0] - 1, t.x, t.y)
    assert invariant_violations(1, est, scenario.targets) == []


def test_monitor_reports_a_listed_target_outside_its_set_and_accepts_it_inside(scenario):
    t = scenario.targets[0]
    est = fresh_estimate(scenario.params.region)
    est.unexplored.pieces[:] = EMPTY        # listed: the Xbar_l no longer matter for it
    others = [o for o in scenario.targets if o.target_id != t.target_id]
    est.targets = {o.target_id: box(o.x - 2, o.y - 2, o.x + 2, o.y + 2) for o in others}
    est.targets[t.target_id] = box(t.x - 3, t.y - 3, t.x + 3, t.y + 3)
    assert invariant_violations(4, est, scenario.targets) == []
    est.targets[t.target_id] = box(t.x + 1, t.y + 1, t.x + 4, t.y + 4)
    got = invariant_violations(4, est, scenario.targets)
    assert [(v.uav_id, v.target_id, v.reason) for v in got] == [
        (4, t.target_id, "target listed but outside its set estimate")]


# --- the independent verifier (verify.py, sets.jsonl) ------------------------------------

@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """An in-process mission of 4 steps with every UAV's sets of step 3 recorded."""
    from uav_search_tools.runner import MissionParams, paper_scenario, run
    out = tmp_path_factory.mktemp("rec")
    run(paper_scenario(SEED), MissionParams(duration=2.0), str(out), True, sets_steps={3})
    return out


def _verify(directory, capsys):
    from uav_search_tools.verify import main
    code = main([str(directory)])
    return code, capsys.readouterr().out


def _tampered(recorded, tmp_path, edit):
    """A copy of the recording whose single sets line went through ``edit(rec)``."""
    (tmp_path / "scenario.yaml").write_text((recorded / "scenario.yaml").read_text())
    lines = (recorded / "sets.jsonl").read_text().splitlines()
    assert len(lines) == 1
    rec = json.loads(lines[0])
    edit(rec)
    (tmp_path / "sets.jsonl").write_text(json.dumps(rec) + "\n")
    return tmp_path


def _cut(hexwkb, hole):
    return shapely.to_wkb(shapely.from_wkb(bytes.fromhex(hexwkb)).difference(hole)).hex()


def _recorded_sets(recorded):
    return json.loads((recorded / "sets.jsonl").read_text().splitlines()[0])


def _unlisted(recorded, scenario):
    """(uav, target, detectable cones, other cones): a mixed target that UAV does not list."""
    rec = _recorded_sets(recorded)
    for uav, sets in sorted(rec["uavs"].items()):
        unlisted = {t.target_id for t in scenario.targets} - {int(j) for j in sets["targets"]}
        if any(0 < sum(t.detectable_cones) < 8 for t in scenario.targets if t.target_id in unlisted):
            return (uav,) + mixed_target(scenario, unlisted)
    raise AssertionError("every mixed target is listed by every UAV")


def test_verify_passes_the_untampered_recording(recorded, capsys):
    code, out = _verify(recorded, capsys)
    assert code == 0 and "verify: 1 steps, 10 targets, 0 violations" in out, out


@pytest.mark.parametrize("whole", [False, True], ids=["piece", "whole-set"])
def test_verify_fails_when_a_detectable_cones_set_loses_a_target(recorded, tmp_path, scenario, capsys, whole):
    """The piece around the target cut out of Xbar_l, or the whole Xbar_l recorded empty."""
    uav, t, ok, _ = _unlisted(recorded, scenario)
    hole = box(t.x - 1.0, t.y - 1.0, t.x + 1.0, t.y + 1.0)

    def edit(rec):
        sets = rec["uavs"][uav]["unexplored"]
        assert shapely.from_wkb(bytes.fromhex(sets[ok[0] - 1])).covers(shapely.Point(t.x, t.y))
        sets[ok[0] - 1] = "" if whole else _cut(sets[ok[0] - 1], hole)
    code, out = _verify(_tampered(recorded, tmp_path, edit), capsys)
    assert code == 1, out
    # the whole set empty also loses every other unlisted target detectable from that cone
    sets = _recorded_sets(recorded)["uavs"][uav]
    before = shapely.from_wkb(bytes.fromhex(sets["unexplored"][ok[0] - 1]))
    lost = [o.target_id for o in scenario.targets if str(o.target_id) not in sets["targets"]
            and o.detectable_cones[ok[0] - 1] and before.covers(shapely.Point(o.x, o.y))] if whole else [t.target_id]
    assert t.target_id in lost
    want = [f"step 3: UAV {uav}, target {j}: unlisted target outside Xbar for cones [{ok[0]}]" for j in lost]
    assert out.splitlines() == want + [f"verify: 1 steps, 10 targets, {len(lost)} violations"]


def test_verify_passes_when_the_removed_piece_covers_no_target(recorded, tmp_path, scenario, capsys):
    hole = far_from_targets(scenario)

    def edit(rec):
        for s in rec["uavs"].values():
            before = sum(shapely.from_wkb(bytes.fromhex(h)).area for h in s["unexplored"] if h)
            s["unexplored"] = [_cut(h, hole) if h else h for h in s["unexplored"]]
            assert sum(shapely.from_wkb(bytes.fromhex(h)).area for h in s["unexplored"] if h) < before
    code, out = _verify(_tampered(recorded, tmp_path, edit), capsys)
    assert code == 0 and "0 violations" in out, out


def test_verify_passes_when_the_removed_cone_is_not_detectable_at_the_target(recorded, tmp_path, scenario, capsys):
    uav, t, _, not_ok = _unlisted(recorded, scenario)
    hole = box(t.x - 1.0, t.y - 1.0, t.x + 1.0, t.y + 1.0)

    def edit(rec):
        sets = rec["uavs"][uav]["unexplored"]
        assert any(shapely.from_wkb(bytes.fromhex(sets[l - 1])).covers(shapely.Point(t.x, t.y)) for l in not_ok)
        for l in not_ok:
            sets[l - 1] = _cut(sets[l - 1], hole)
    code, out = _verify(_tampered(recorded, tmp_path, edit), capsys)
    assert code == 0 and "0 violations" in out, out


# --- Fig. 5 metric groups, by hand ----------------------------------------------------------

def test_fig5_metric_groups_by_hand():
    """Two UAVs on a 100 m x 100 m region (tiles of 50 m).

    UAV A: Xbar_l = [0, 10 l] x [0, 10] (l = 1..8), area 100 l; targets 1 = [0,2]x[0,3]
    and 2 = [1,3]x[0,3] (6 m^2 each, union [0,3]x[0,3] = 9 m^2).
    UAV B: Xbar_1 = the whole region (10000 m^2), the others empty; no target.
    Per-cone means: l = 1: (100 + 10000) / 2 = 5050; l >= 2: 100 l / 2 = 50 l
      -> [5050, 100, 150, 200, 250, 300, 350, 400].
    Low cones 1-4: (5050 + 100 + 150 + 200) / 4 = 1375; high cones 5-8: (250 + 300 + 350 + 400) / 4 = 325.
    phi(Xbar) (12): A: union = [0,80]x[0,10] = 800; B: 10000 -> mean 5400.
    phi(X): A 9, B 0 -> mean 4.5.
    Phi (13): A: 6 + 6 + (100 + ... + 800) / 8 = 12 + 3600 / 8 = 462; B: 10000 / 8 = 1250.
    Phi_k (14): (462 + 1250) / 2 = 856.
    """
    region = (0.0, 0.0, 100.0, 100.0)
    tiling = Tiling(region, 50.0)
    a = tiled(tiling, [box(0, 0, 10 * l, 10) for l in range(1, 9)])
    b = tiled(tiling, [box(*region)] + [EMPTY] * 7)
    ea = Estimate(targets={1: box(0, 0, 2, 3), 2: box(1, 0, 3, 3)}, unexplored=a)
    eb = Estimate(targets={}, unexplored=b)
    m = fig5_metrics([ea, eb], [{}, {}])
    assert m["unexplored_area_per_cone"] == pytest.approx([5050, 100, 150, 200, 250, 300, 350, 400])
    assert m["unexplored_area_low_cones"] == pytest.approx(1375.0)
    assert m["unexplored_area_high_cones"] == pytest.approx(325.0)
    assert m["unexplored_area"] == pytest.approx(5400.0)
    assert m["target_set_area"] == pytest.approx(4.5)
    assert m["uncertainty"] == pytest.approx(856.0)
