"""In-process mission: world + N agents, no ROS, lockstep at period T.

Per step k, exactly as the distributed system does it (each UAV's step
protocol is agent_step.AgentStep, the one its node drives):
  1. the world sends each UAV its observation (state, detections, neighbours);
  2. each agent updates its estimator and shares its atomic estimate, as a
     delta (estimate_delta.py: the pieces changed since its neighbours
     last heard from it, rebuilt by each receiver into the whole estimate);
  3. each agent fuses the estimates of its neighbours in range at step k;
  4. agents plan in order of UAV id, each using the plans of the lower-id
     neighbours in range (eq. 24);
  5. the world applies every UAV's first input.
Estimates and plans between UAVs pass through the relay's fault model
(``link``: loss, delay in steps, duplication; none by default): a delayed
estimate is fused when it arrives (sound: docs/model.md), a plan that is
late is of no use and dropped; what the links deliver at step k is all a
UAV gets before it plans. Plans go to every neighbour in range: the higher
ids use them (eq. 24), every UAV hears the task claims in them (tasks.py).
Deterministic for a seed.

With f = estimator.byzantine_tolerance >= 1 each UAV also shares its own-only
record (estimation/corroboration.py) right after its estimate; the UAVs' radios
forward records unchanged, so a record reaches every UAV in its author's
connected component of the communication graph at that step, each copy through
its own faulty link (the same fault model), delivered before fusion.

UAV faults (``lose``, ``join``: (uav id, time s) pairs): a UAV lost at t has
an agent that stops at t for good, one that joins at t an agent that starts
then (a fresh agent, as a restart): a UAV that joins at t takes off at t, it
waits at its start until then (world.World.advance, ``grounded``). While a
lost UAV's agent is silent the world flies it on its last input (lost-link);
the neighbours in range of a silent or grounded UAV still list it (its radio
is on, so the others' claim lease runs out, tasks.py), nothing reaches its
agent, and the metrics and the certificate are of the UAVs whose agents run
("certify with whoever is left").
"""
from dataclasses import dataclass, field, replace
from functools import partial
import time

from uav_search_agent.agent import Agent, AgentParams
from uav_search_agent.planning.raster import TemplateLibrary
from uav_search_agent.agent_step import AgentStep
from uav_search_agent.evidence import gather
from uav_search_world.link_faults import FaultyLinks, LinkFaultParams
from uav_search_world.relay import connected
from uav_search_world.results import ResultsWriter, outcome, sets_row
from uav_search_world.scenario import Scenario, ScenarioParams, generate
from uav_search_world.truth import certify_threshold, step_metrics, summarize
from uav_search_world.world import World, WorldParams


@dataclass(frozen=True)
class MissionParams:
    duration: float = 600.0                 # s
    planner: str = "mpc"                    # agent.PLANNERS: "mpc", "lawnmower" or "cover"
    check_invariant: bool = True
    stop_when_certified: bool = False       # end the mission at the first certified step (truth.py)
    lose: tuple = ()                        # ((uav id, time s), ...): its agent stops then, for good
    join: tuple = ()                        # ((uav id, time s), ...): its agent starts then
    agent: AgentParams = field(default_factory=AgentParams)
    world: WorldParams = field(default_factory=WorldParams)
    link: LinkFaultParams = field(default_factory=LinkFaultParams)


def agent_params_for(scenario, mission):
    """Agent parameters consistent with the scenario (the region X_T) and the planner."""
    a = mission.agent
    return replace(a, estimator=replace(a.estimator, region=tuple(scenario.params.region),
                                        search_area=scenario.params.search_area), planner=mission.planner)


class Mission:
    def __init__(self, scenario, params=MissionParams()):
        self.scenario, self.params = scenario, params
        ap = agent_params_for(scenario, params)
        self.world = World(scenario, params.world, ap.seeker, ap.dynamics, ap.estimator.noise_bound)
        ids = self.world.uav_ids
        library = TemplateLibrary()                # one set of footprint templates for the fleet
        self.agents = {i: Agent(i, ap, fleet=ids, library=library) for i in ids}
        corroborate = ap.estimator.byzantine_tolerance > 0
        self.agent_steps = {i: AgentStep(a, ids, partial(self._share, i), partial(self._planned, i),
                                         share_record=partial(self._share_record, i) if corroborate else None)
                            for i, a in self.agents.items()}
        self.steps = int(round(params.duration / ap.dynamics.period))
        self.period = ap.dynamics.period
        self.timing = {"estimator": [], "mpc": []}
        self.estimate_bytes = []                  # per UAV and step: WKB bytes of the sets of its delta estimate
        self.record_bytes = []                    # per UAV and step: the same of its record (f >= 1)
        self.union_caches = {}
        self.estimate_links, self.plan_links = FaultyLinks(params.link), FaultyLinks(params.link)
        self.record_links = FaultyLinks(params.link)
        self.lost, self.joins = dict(params.lose), dict(params.join)
        unknown = sorted((set(self.lost) | set(self.joins)) - set(ids))
        if unknown:
            raise ValueError(f"lose/join: UAV(s) {unknown} not in the fleet {sorted(ids)}")

    def running(self, k):
        """The UAVs whose agents run at step k (joined, not lost)."""
        t = k * self.period
        return [i for i in sorted(self.agent_steps) if self.joins.get(i, 0.0) <= t < self.lost.get(i, float("inf"))]

    def step(self):
        """One lockstep period; returns the per-step record. Everything the links
        deliver at step k arrives before any UAV plans; the UAVs plan in id order,
        each once what the links delivered to it is in (AgentStep.expire)."""
        w, k = self.world, self.world.step_index
        self.last_neighbours = neighbours = w.neighbours()     # in range at step k (tests)
        self.last_components = {i: connected(neighbours, i) for i in neighbours}   # multi-hop (records)
        self.inputs = {}
        running = self.running(k)
        for i in running:
            obs = w.observe(i)
            self.agent_steps[i].observe(k, obs.state, obs.detections, sorted(neighbours[i]))
        shared = {i: self.agents[i].estimate() for i in running}
        self.last_shared = shared                 # each UAV's whole state at step k (tests, recordings)
        record = self.metrics(k, shared)
        for r, s, delta in self.estimate_links.due(k):
            if r in shared:
                self.agent_steps[r].receive_estimate(s, delta.step, delta)
        for r, s, delta in self.record_links.due(k):
            if r in shared:
                self.agent_steps[r].receive_record(s, delta.step, delta)
        for i in running:
            for r, s, (step, plan) in self.plan_links.due(k):
                if r in shared:
                    self.agent_steps[r].receive_plan(s, step, plan)
            self.agent_steps[i].expire()
        for kind, name in (("estimator", "estimator"), ("mpc", "planner")):
            self.timing[kind].extend(self.agent_steps[i].busy[name] for i in running)
        w.advance(self.inputs, grounded={i for i, t in self.joins.items() if k * self.period < t})
        return record

    def _share(self, i, step, delta):
        """UAV i's estimate delta, to its neighbours in range through the links."""
        self.estimate_bytes.append(self.agents[i].sender.last_bytes)
        self.estimate_links.submit(step, i, sorted(self.last_neighbours[i]), delta, "estimate")

    def _share_record(self, i, step, delta):
        """UAV i's record delta, to every other UAV of its connected component (forwarded unchanged)."""
        self.record_bytes.append(self.agents[i].record_sender.last_bytes)
        self.record_links.submit(step, i, self.last_components[i], delta, "record")

    def _planned(self, i, step, state, inputs):
        """UAV i's plan and claims, to its neighbours in range (eq. 24; tasks.py); its first input, to the world."""
        self.inputs[i] = inputs[0]
        plan = (step, (state, inputs, self.agents[i].claims()))
        self.plan_links.submit(step, i, sorted(self.last_neighbours[i]), plan, "plan")

    def metrics(self, k, shared):
        """Fig. 5 metrics and invariant check of the estimates shared at step k
        (after each UAV's own observation, before fusion): exactly what the
        world node sees on the relay."""
        ids = sorted(shared)
        return step_metrics(k, self.period, [shared[i] for i in ids], ids, self.scenario.targets,
                            self.params.check_invariant, [self.union_caches.setdefault(i, {}) for i in ids],
                            dict(self.world.states), certify_threshold(self.scenario.params))

    def summary_fields(self, summary):
        """What the mission adds to its ``summary``: the fleet's accusations (evidence.py)."""
        return {"accused": gather(s.evidence.summary() for s in self.agent_steps.values())}

    def sets_record(self, k):
        """Every UAV's sets after step k (after fusion), for figures and the independent checker."""
        return sets_row(k, {i: a.estimator for i, a in self.agents.items()})


def run(scenario, params=MissionParams(), out_dir=None, record_sets=False, progress=None, sets_steps=None,
        mission=None):
    """Run a whole mission (``mission``: a Mission of ``scenario`` and ``params`` made
    by the caller, e.g. insider.py's); returns (records, summary, mission). Writes files if
    out_dir (results.ResultsWriter); with record_sets, every UAV's sets at every
    step, or at the steps in ``sets_steps``, to sets.jsonl. ``progress(record,
    steps)`` is called after every step. Ctrl-C ends it as "interrupted", with
    everything up to the last step written, and re-raises."""
    mission = mission or Mission(scenario, params)
    writer = ResultsWriter(out_dir, scenario)
    records, status = [], "aborted"
    t0 = time.perf_counter()
    try:
        for _ in range(mission.steps):
            records.append(mission.step())
            writer.record(records[-1])
            if record_sets and (sets_steps is None or records[-1]["step"] in sets_steps):
                writer.sets(mission.sets_record(records[-1]["step"]))
            if progress:
                progress(records[-1], mission.steps)
            if params.stop_when_certified and records[-1]["certified"] or writer.failure:
                break
        status = "completed"
    except KeyboardInterrupt:
        status = "interrupted"
        raise
    finally:
        summary = summarize(records, scenario, time.perf_counter() - t0, mission.period)
        summary["planner"] = params.planner
        summary.update(mission.summary_fields(summary))
        if params.lose or params.join:
            summary["uav_faults"] = {"lose": [list(e) for e in params.lose], "join": [list(e) for e in params.join]}
        summary = writer.finish(outcome(summary, status))
    return records, summary, mission


def uav_at(text):
    """(uav id, time s) of "<id>@<seconds>" (the --lose / --join options), or ValueError."""
    uav, sep, t = text.partition("@")
    try:
        out = (int(uav), float(t))
    except ValueError:
        out = None
    if not sep or out is None or out[0] < 0 or not out[1] >= 0 or out[1] == float("inf"):
        raise ValueError(f"expected <uav id>@<seconds>, e.g. 3@60, got {text!r}")
    return out


def add_fault_arguments(ap):
    """--lose and --join (runner.MissionParams.lose / join) on an ArgumentParser."""
    ap.add_argument("--lose", type=uav_at, action="append", default=[], metavar="ID@S",
                    help="UAV ID's agent stops at S seconds for good (lost-link: the world flies it on its last "
                    "input); repeatable")
    ap.add_argument("--join", type=uav_at, action="append", default=[], metavar="ID@S",
                    help="UAV ID takes off at S seconds (until then it waits at its start, its agent not yet "
                    "running); repeatable")


def paper_scenario(seed, **overrides):
    return generate(seed, ScenarioParams(**overrides))


def preset_mission(preset, **kwargs):
    """MissionParams with the UAV model, planners and world of ``preset`` (presets.Preset)."""
    return MissionParams(agent=preset.agent, world=preset.world, **kwargs)


def with_byzantine_tolerance(params, f):
    """``params`` (MissionParams) with estimator.byzantine_tolerance = f, or unchanged if f is None."""
    if f is None:
        return params
    a = params.agent
    return replace(params, agent=replace(a, estimator=replace(a.estimator, byzantine_tolerance=f)))


def add_byzantine_argument(ap):
    """--byzantine-tolerance (estimator.byzantine_tolerance) on an ArgumentParser."""
    ap.add_argument("--byzantine-tolerance", type=int, default=None, metavar="F",
                    help="UAVs that may lie with their own keys: exploration counts where F + 1 UAVs' own clears "
                    "cover it (default: the parameter file's, 0)")


def preset_scenario(preset, seed, uavs=None):
    """The scenario a world node loading ``preset`` (presets.Preset) draws for ``seed``,
    with ``uavs`` UAVs instead of the preset's if given."""
    params = preset.scenario if uavs is None else replace(preset.scenario, uav_count=uavs)
    return generate(seed, params.validate(), preset.agent.seeker)


__all__ = ["Mission", "MissionParams", "run", "uav_at", "add_fault_arguments", "add_byzantine_argument",
           "with_byzantine_tolerance", "paper_scenario", "preset_mission",
           "preset_scenario", "Scenario"]
