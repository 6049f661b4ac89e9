"""Issue 18's insider attacks, in-process and ROS-free (uav_search_tools/insider.py):
one UAV lies with its own key. With f = estimator.byzantine_tolerance = 1 no honest
UAV's sets break; with f = 0 the all-explored lie breaks them (so these tests can
fail); the evidence (evidence.py) names the liar, and never an honest UAV."""
from dataclasses import replace
import math

import numpy as np
import pytest
import shapely

from uav_search_agent.evidence import Evidence, gather, plan_jump
from uav_search_agent.model.dynamics import DynamicsParams, UavState, step
from uav_search_agent.model.polygons import EMPTY
from uav_search_agent.model.tiles import TiledSets, Tiling
from uav_search_world.scenario import ScenarioParams, generate
from uav_search_world.truth import honest_violations, step_metrics, violations_by_uav
from uav_search_tools.insider import MODES, InsiderMission, Liar, liar_arg
from uav_search_tools.runner import MissionParams, run

SMALL = (0.0, 0.0, 150.0, 150.0)
LIAR = 2


def small_scenario(seed):
    return generate(seed, ScenarioParams(region=SMALL, uav_start_region=SMALL, obstacle_count=2, target_count=4,
                                         uav_count=3))


def insider_run(seed, mode, f, duration=12.0, start=2.0):
    scenario = small_scenario(seed)
    params = MissionParams(duration=duration, planner="cover")
    if f:
        a = params.agent
        params = replace(params, agent=replace(a, estimator=replace(a.estimator, byzantine_tolerance=f)))
    mission = InsiderMission(scenario, params, [Liar(LIAR, mode, start)])
    told = []
    for s in mission.agent_steps.values():
        s.evidence.tell = told.append
    records, summary, _ = run(scenario, params, mission=mission)
    return records, summary, told


# --- per-UAV accounting (item 4) ----------------------------------------------------------------
def test_violations_are_counted_per_uav_and_the_honest_ones_apart():
    scenario = small_scenario(1)
    t = scenario.targets[0]
    explored = TiledSets(Tiling(SMALL, 50.0), np.full((8, 9), EMPTY, dtype=object))
    whole = TiledSets.full(Tiling(SMALL, 50.0), 8)
    est = [type("E", (), {"targets": {}, "unexplored": u})() for u in (whole, explored, whole)]
    rec = step_metrics(0, 0.5, est, [1, 2, 3], [t])
    assert rec["invariant_violations_by_uav"] == {"1": 0, "2": 1, "3": 0} and rec["invariant_violations"] == 1
    by_uav = violations_by_uav([rec, rec])
    assert by_uav == {"1": 0, "2": 2, "3": 0}
    assert honest_violations(by_uav, [2]) == 0 and honest_violations(by_uav, [3]) == 2


# --- the attacks (items 1-3) --------------------------------------------------------------------
@pytest.mark.parametrize("seed", [1, 2])
@pytest.mark.parametrize("mode", ["all-explored-direct", "all-explored-relay"])
def test_all_explored_breaks_honest_uavs_without_tolerance(mode, seed):
    _, summary, _ = insider_run(seed, mode, f=0)
    assert summary["honest_violations"] > 0 and summary["failed"]


@pytest.mark.parametrize("seed, start", [(1, 0.0), (2, 2.0), (3, 5.0), (4, 2.0)])
@pytest.mark.parametrize("mode", MODES)
def test_one_liar_breaks_no_honest_uav_with_tolerance_one(mode, seed, start):
    records, summary, _ = insider_run(seed, mode, f=1, start=start)
    honest = [str(i) for i in (1, 3)]
    assert len(records) == 24 and summary["liars"] == {str(LIAR): mode}
    assert summary["honest_violations"] == 0
    assert all(r["invariant_violations_by_uav"][i] == 0 for r in records for i in honest)
    assert set(summary["accused"]) <= {str(LIAR)}                 # an honest UAV is never named


def test_a_record_clearing_what_an_honest_uav_detected_names_its_author():
    _, summary, told = insider_run(2, "all-explored-relay", f=1, start=0.0)
    assert summary["accused"].get(str(LIAR), 0) >= 1 and set(summary["accused"]) == {str(LIAR)}
    assert any(f"UAV {LIAR} lied (cleared-over-detection" in line for line in told)


def test_a_far_plan_names_its_sender_and_no_one_else():
    _, summary, told = insider_run(1, "far-plan", f=0, duration=6.0)
    assert summary["accused"].get(str(LIAR), 0) >= 1 and set(summary["accused"]) == {str(LIAR)}
    assert summary["honest_violations"] == 0
    assert any(f"UAV {LIAR} lied (plan-jump" in line for line in told)


# --- the evidence, on hand-made data --------------------------------------------------------------
def test_an_honest_plan_never_jumps_whatever_input_was_applied():
    dyn, rng = DynamicsParams(), np.random.default_rng(4)
    for _ in range(200):
        s0 = UavState(rng.uniform(0, 300), rng.uniform(0, 300), 100.0, 0.0, rng.uniform(-math.pi, math.pi),
                      rng.uniform(-0.3, 0.3), 0.0)
        planned = rng.uniform(-0.15, 0.15, 2)
        s, k = s0, 0
        for _ in range(int(rng.integers(1, 6))):           # applied: the plan's first input, or any other
            s, k = step(s, planned[0] if k == 0 and rng.random() < 0.5 else rng.uniform(-0.15, 0.15), dyn), k + 1
        assert plan_jump((10, s0, tuple(planned)), 10 + k, s, dyn) is None
        assert plan_jump((10 + k, s, tuple(planned)), 10, s0, dyn) is None       # an older plan, late
    s1 = step(s0, planned[0], dyn)
    assert plan_jump((10, s0, tuple(planned)), 11, replace(s1, x=s1.x + 2.0), dyn) is not None
    assert plan_jump((10, s0, tuple(planned)), 10, replace(s0, y=s0.y + 1.0), dyn) is not None   # equivocation


def test_a_record_clearing_a_detected_target_names_its_author():
    tiling = Tiling(SMALL, 50.0)
    seen = shapely.box(60, 60, 66, 66)                   # UAV 1's own X_{1,7}

    def clear(*cut):                                     # X_T minus cut[l] for each cone l
        sets = TiledSets.full(tiling, 8)
        sets.subtract(list(cut))
        return sets
    everywhere = clear(*[shapely.box(50, 50, 80, 80)] * 8)
    one_cone_left = clear(*[shapely.box(50, 50, 80, 80)] * 7, EMPTY)          # cone 8 not looked from
    touching = clear(*[shapely.box(50, 50, 80, 80)] * 7, shapely.box(50, 50, 66, 80))   # leaves x = 66
    ev = Evidence(1, DynamicsParams())
    got = ev.clears(5, {7: seen}, {2: ({}, everywhere), 3: ({7: seen}, everywhere), 4: ({}, touching),
                                   5: ({}, one_cone_left), 6: ({}, TiledSets.full(tiling, 8))})
    assert [(a.uav, a.kind) for a in got] == [(2, "cleared-over-detection")]
    assert ev.clears(6, {7: seen}, {2: ({}, everywhere)}) == []          # named once per (author, target)
    assert ev.summary() == {"2": 1} and gather([ev.summary(), {"2": 2, "4": 1}]) == {"2": 3, "4": 1}


def test_liar_argument():
    assert liar_arg("2:mitm") == Liar(2, "mitm") and liar_arg("3:far-plan@20") == Liar(3, "far-plan", 20.0)
    for bad in ("2", "2:lie", "x:mitm", "2:mitm@-1", "2:mitm@inf", "-1:mitm"):
        with pytest.raises(ValueError, match="expected <uav id>:<mode>"):
            liar_arg(bad)
    with pytest.raises(ValueError, match="not in the fleet"):
        InsiderMission(small_scenario(1), MissionParams(duration=1.0), [Liar(9, MODES[0])])
