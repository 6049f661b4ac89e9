"""In-process mission: world + N agents, no ROS, lockstep at period T.

Per step k, exactly as the distributed system does it:
  1. the world sends each UAV its observation (state, detections, neighbours);
  2. each agent updates its estimator and shares its atomic estimate;
  3. each agent fuses the estimates of its neighbours in range at step k;
  4. agents plan in order of UAV id, each using the plans of the lower-id
     neighbours in range (eq. 24);
  5. the world applies every UAV's first input.
Deterministic for a seed.
"""
from dataclasses import dataclass, field, replace
import json
import os
import time

from uav_search_agent.agent import Agent, AgentParams
from uav_search_agent.polygons import to_wkb
from uav_search_world.scenario import Scenario, ScenarioParams, generate
from uav_search_world.truth import step_metrics, summarize
from uav_search_world.world import World, WorldParams


@dataclass(frozen=True)
class MissionParams:
    duration: float = 600.0                 # s
    planner: str = "mpc"                    # agent.PLANNERS: "mpc", "lawnmower" or "cover"
    check_invariant: bool = True
    stop_when_certified: bool = False       # end the mission at the first certified step (truth.py)
    agent: AgentParams = field(default_factory=AgentParams)
    world: WorldParams = field(default_factory=WorldParams)


def agent_params_for(scenario, mission):
    """Agent parameters consistent with the scenario (region, noise bound) and planner."""
    a = mission.agent
    est = replace(a.estimator, region=tuple(scenario.params.region), noise_bound=tuple(mission.world.noise_bound))
    return replace(a, estimator=est, planner=mission.planner)


class Mission:
    def __init__(self, scenario, params=MissionParams()):
        self.scenario, self.params = scenario, params
        ap = agent_params_for(scenario, params)
        self.world = World(scenario, params.world, ap.seeker, ap.dynamics)
        ids = self.world.uav_ids
        self.agents = {i: Agent(i, ap, fleet=ids) for i in ids}
        self.steps = int(round(params.duration / ap.dynamics.period))
        self.period = ap.dynamics.period
        self.timing = {"estimator": [], "mpc": []}
        self.union_caches = {}

    def step(self):
        """One lockstep period; returns the per-step record."""
        w, k = self.world, self.world.step_index
        neighbours = w.neighbours()
        est_time = {}
        for i, agent in self.agents.items():
            obs = w.observe(i)
            t0 = time.perf_counter()
            agent.observe(obs.state, obs.detections)
            est_time[i] = time.perf_counter() - t0
        shared = {i: a.estimate() for i, a in self.agents.items()}
        self.last_shared = shared                 # what each UAV shared at step k (tests, recordings)
        record = self.metrics(k, shared)
        for i, agent in self.agents.items():
            t0 = time.perf_counter()
            for n in sorted(neighbours[i]):
                agent.fuse(shared[n])
            self.timing["estimator"].append(est_time[i] + time.perf_counter() - t0)
        plans, inputs = {}, {}
        for i in sorted(self.agents):
            t0 = time.perf_counter()
            lower = [plans[n] for n in sorted(neighbours[i]) if n < i]
            seq = self.agents[i].plan(lower)
            self.timing["mpc"].append(time.perf_counter() - t0)
            plans[i] = (w.states[i], seq)
            inputs[i] = seq[0]
        w.advance(inputs)
        return record

    def metrics(self, k, shared):
        """Fig. 5 metrics and invariant check of the estimates shared at step k
        (after each UAV's own observation, before fusion): exactly what the
        world node sees on the relay."""
        ids = sorted(shared)
        return step_metrics(k, self.period, [shared[i] for i in ids], ids, self.scenario.targets,
                            self.params.check_invariant, [self.union_caches.setdefault(i, {}) for i in ids],
                            dict(self.world.states))

    def sets_record(self, k):
        """Every UAV's sets after step k (after fusion), as WKB hex, for an independent checker."""
        return {"step": k, "uavs": {str(i): {
            "targets": {str(j): to_wkb(x).hex() for j, x in sorted(a.estimator.targets.items())},
            "unexplored": [to_wkb(a.estimator.unexplored.set_of(l)).hex() for l in range(a.cone_count)]}
            for i, a in sorted(self.agents.items())}}


def run(scenario, params=MissionParams(), out_dir=None, record_sets=False, progress=None, sets_steps=None):
    """Run a whole mission; returns (records, summary, mission). Writes files if
    out_dir; with record_sets, every UAV's sets at every step, or at the steps
    in ``sets_steps``, to sets.jsonl."""
    mission = Mission(scenario, params)
    records, sets_file = [], None
    if out_dir:
        os.makedirs(out_dir, exist_ok=True)
        scenario.save(os.path.join(out_dir, "scenario.yaml"))
        if record_sets:
            sets_file = open(os.path.join(out_dir, "sets.jsonl"), "w")
    t0 = time.perf_counter()
    try:
        for _ in range(mission.steps):
            records.append(mission.step())
            stop = params.stop_when_certified and records[-1]["certified"]
            if sets_file and (sets_steps is None or records[-1]["step"] in sets_steps):
                sets_file.write(json.dumps(mission.sets_record(records[-1]["step"])) + "\n")
            if progress:
                progress(len(records), mission.steps)
            if stop:
                break
    finally:
        if sets_file:
            sets_file.close()
    wall = time.perf_counter() - t0
    summary = summarize(records, scenario, wall, mission.period)
    summary["planner"] = params.planner
    if out_dir:
        write_results(out_dir, records, summary)
    return records, summary, mission


def write_results(out_dir, records, summary):
    with open(os.path.join(out_dir, "metrics.jsonl"), "w") as f:
        for r in records:
            f.write(json.dumps(r) + "\n")
    with open(os.path.join(out_dir, "summary.json"), "w") as f:
        json.dump(summary, f, indent=2)


def paper_scenario(seed, **overrides):
    return generate(seed, ScenarioParams(**overrides))


__all__ = ["Mission", "MissionParams", "run", "paper_scenario", "Scenario"]
