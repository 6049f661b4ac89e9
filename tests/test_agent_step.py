"""The agent's step protocol (agent_step.AgentStep), ROS-free, with a fake agent
and a fake clock: early and late estimates and plans, the deadline, the plan
chain in id order, and the checks of senders and observations."""
from types import SimpleNamespace

import pytest

from uav_search_agent.agent_step import AgentStep


class FakeAgent:
    """Records what the step protocol asks of an agent, in order."""

    def __init__(self, uav_id):
        self.uav_id, self.state, self.calls = uav_id, None, []
        self.stream = SimpleNamespace(gaps=0)
        self.evidence = SimpleNamespace(plan=lambda *a: None, records=lambda *a: [], summary=dict, tell=None)

    def observe(self, state, detections):
        self.state = state
        self.calls.append(("observe", state))

    def share(self, step, neighbours):
        return ("delta", self.uav_id, step)

    def prepare(self):
        self.calls.append(("prepare",))

    def receive(self, sender, delta):
        return ("estimate", sender, delta)

    def fuse(self, estimate):
        self.calls.append(("fuse", estimate[1], estimate[2]))

    def plan(self, neighbour_plans):
        self.calls.append(("plan", list(neighbour_plans)))
        return (0.1, 0.2)

    def in_range(self, step, neighbours):
        self.calls.append(("in_range", step, tuple(neighbours)))

    def hear(self, sender, step, claims):
        self.calls.append(("hear", sender, step, claims))


def plan(name):
    """A neighbour's plan (start_state, inputs, claims) named ``name``."""
    return (name, "u", ("claims", name))


def kept(name):
    """What the step keeps of it for the planner: (start_state, inputs)."""
    return (name, "u")


class Clock:
    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now


def make(uav_id=2, fleet=(1, 2, 3, 4), wait_timeout=1.0, clock=None):
    agent, out, warnings = FakeAgent(uav_id), [], []
    step = AgentStep(agent, fleet, lambda k, delta: out.append(("share", k, delta)),
                     lambda k, state, inputs: out.append(("planned", k, state, inputs)),
                     wait_timeout, clock, warnings.append)
    return step, agent, out, warnings


def fused(agent):
    return [(sender, delta) for kind, *rest in agent.calls if kind == "fuse" for sender, delta in [rest]]


def planned_with(agent):
    return [c[1] for c in agent.calls if c[0] == "plan"]


def test_a_step_shares_then_fuses_every_neighbour_then_plans_after_the_lower_ids():
    step, agent, out, _ = make(uav_id=2)
    step.observe(5, "x5", {}, (1, 3))
    assert out == [("share", 5, ("delta", 2, 5))] and agent.calls == [("observe", "x5"), ("in_range", 5, (1, 3)),
                                                                 ("prepare",)]
    step.receive_estimate(3, 5, "d3")
    assert not step.poll() and fused(agent) == []                  # waits for UAV 1's estimate
    step.receive_estimate(1, 5, "d1")
    assert not step.poll() and step.fused
    assert fused(agent) == [(1, "d1"), (3, "d3")]                   # (step, sender) order, not arrival order
    step.receive_plan(3, 5, plan("p3"))                              # a higher id: never used
    assert not step.poll() and not step.planned                     # waits for UAV 1's plan only
    step.receive_plan(1, 5, plan("p1"))
    assert step.poll() and step.planned
    assert planned_with(agent) == [[kept("p1")]] and out[-1] == ("planned", 5, "x5", (0.1, 0.2))
    assert not step.poll() and len(out) == 2                        # a step is planned once
    assert step.late_fused == 0 and step.waits_timed_out == 0


def test_the_lowest_id_plans_once_fused_without_waiting_for_plans():
    step, agent, out, _ = make(uav_id=1)
    step.observe(0, "x0", {}, (2, 3))
    step.receive_estimate(2, 0, "d2")
    step.receive_estimate(3, 0, "d3")
    assert step.poll() and planned_with(agent) == [[]]


def test_estimates_and_plans_of_the_next_step_before_its_observation_are_kept_for_it():
    step, agent, out, _ = make(uav_id=3)
    step.observe(5, "x5", {}, (1, 2))
    step.receive_estimate(1, 5, "d1")
    step.receive_estimate(2, 6, "early2")          # step 6, while at step 5
    step.receive_plan(1, 6, plan("early-p1"))
    step.receive_plan(2, 6, plan("early-p2"))
    assert not step.poll()
    assert step.expire() and fused(agent) == [(1, "d1"), (2, "early2")]   # every estimate held is fused...
    assert planned_with(agent) == [[]]
    step.observe(6, "x6", {}, (2,))                               # UAV 1 is no neighbour at step 6
    assert step.poll()                                            # nothing else to wait for
    assert fused(agent)[-1] == (2, "early2")                      # ...and an early one again at its step
    assert planned_with(agent)[-1] == [kept("early-p2")]                # not UAV 1's: no neighbour at step 6


def test_late_estimates_are_fused_when_they_come_and_late_plans_dropped():
    step, agent, out, _ = make(uav_id=2)
    step.observe(5, "x5", {}, (1,))
    step.receive_estimate(1, 5, "d1")
    assert not step.poll() and fused(agent) == [(1, "d1")]
    step.receive_estimate(1, 4, "old")                            # an earlier step
    step.receive_estimate(3, 5, "unasked")                        # this step, once fused
    assert fused(agent)[1:] == [(1, "old"), (3, "unasked")] and step.late_fused == 2
    step.receive_plan(1, 4, plan("stale"))                              # too late to be of use
    assert not step.poll() and step.plans == {}
    step.receive_plan(1, 5, plan("p1"))
    assert step.poll() and planned_with(agent) == [[kept("p1")]]


def test_every_copy_held_is_fused_in_step_and_sender_order_each_in_arrival_order():
    step, agent, out, _ = make(uav_id=4)
    step.observe(7, "x7", {}, (1, 2, 3))
    for sender, delta in ((3, "a3"), (1, "a1"), (3, "b3"), (2, "a2")):
        step.receive_estimate(sender, 7, delta)
    step.poll()
    assert fused(agent) == [(1, "a1"), (2, "a2"), (3, "a3"), (3, "b3")]


def test_the_wait_ends_at_the_deadline_of_the_fake_clock_naming_the_missing():
    clock = Clock()
    step, agent, out, warnings = make(uav_id=2, wait_timeout=0.5, clock=clock)
    step.observe(3, "x3", {}, (1, 3))
    step.receive_estimate(3, 3, "d3")
    clock.now += 0.5
    assert not step.poll()                                        # at the deadline, not past it
    clock.now += 0.01
    assert step.poll() and fused(agent) == [(3, "d3")] and planned_with(agent) == [[]]
    assert warnings == ["step 3: no estimate from UAV(s) [1] within 0.5 s",
                        "step 3: no plan from UAV(s) [1] within 0.5 s"]
    assert step.waits_timed_out == 1
    assert [len(step.phases[p]) for p in ("estimate_out", "fused", "planned")] == [1, 1, 1]
    assert step.phases["planned"][0] == pytest.approx(510.0)
    step.receive_estimate(1, 3, "d1")                             # it came after all: fused late
    assert fused(agent)[-1] == (1, "d1") and step.late_fused == 1


def test_in_realtime_mode_a_step_waits_at_most_0_6_periods():
    clock = Clock()
    step, agent, _, _ = make(uav_id=2, wait_timeout=5.0, clock=clock)
    step.period = 0.5
    step.observe(0, "x0", {}, (1,))
    clock.now += 0.29
    assert not step.poll()
    clock.now += 0.02
    assert step.poll() and step.waits_timed_out == 1


def test_a_complete_step_is_no_timed_out_wait_even_if_polled_late():
    clock = Clock()
    step, agent, _, warnings = make(uav_id=2, wait_timeout=0.5, clock=clock)
    step.observe(0, "x0", {}, (3,))
    step.receive_estimate(3, 0, "d3")
    clock.now += 10
    assert step.poll() and step.waits_timed_out == 0 and warnings == []


def test_without_a_clock_there_is_no_deadline_and_expire_ends_the_wait():
    step, agent, _, _ = make(uav_id=2)
    step.observe(0, "x0", {}, (1,))
    assert not step.poll() and step.deadline is None
    assert step.expire() and step.waits_timed_out == 1 and step.phases["planned"] == []


def test_senders_are_checked_against_own_id_fleet_and_step():
    step, _, _, _ = make(uav_id=2, fleet=(1, 2, 3))
    assert step.sender_problem("estimate", 2, 0) == "estimate from this UAV's own id 2"
    assert step.sender_problem("plan", 7, 0) == "plan from UAV 7, not in the fleet"
    assert step.sender_problem("plan", 1, 10**6) is None             # not started: any step
    assert step.sender_problem("plan", 1, 9, held_step=7) == "plan for step 9, a future step (current step is 7)"
    step.observe(4, "x4", {}, (1,))
    assert step.sender_problem("estimate", 1, 5) is None             # the next step: kept early
    assert step.sender_problem("estimate", 3, 6) == "estimate for step 6, a future step (current step is 4)"
    assert step.sender_problem("estimate", 3, 10, held_step=9) is None   # a newer observation held: the world is at 9
    assert step.sender_problem("estimate", 3, 11, held_step=9) is not None


def test_observations_for_another_uav_or_an_old_step_are_refused():
    step, _, _, _ = make(uav_id=2)
    assert step.observation_problem(3, 0) == "observation for UAV 3, this is UAV 2"
    assert step.observation_problem(2, 0) is None
    step.observe(4, "x4", {}, ())
    assert step.observation_problem(2, 4) == "observation for step 4, already at step 4"
    assert step.observation_problem(2, 5) is None


def test_stats_name_the_counts_and_phases():
    clock = Clock()
    step, _, _, _ = make(uav_id=2, clock=clock)
    step.observe(0, "x0", {}, ())
    assert step.poll()
    stats = step.stats({"estimate": 1})
    assert stats["uav"] == 2 and stats["last_step"] == 0 and stats["rejections"] == {"estimate": 1}
    assert stats["step_phases_ms"]["planned"]["count"] == 1 and stats["late_fused"] == stats["waits_timed_out"] == 0


def test_the_claims_of_every_plan_are_heard_whatever_its_sender_and_step():
    """A higher id's plan, and a late one, are of no use to the plan chain, but
    their task claims reach the agent (planning/tasks.py); the step tells the
    agent who is in range as it begins."""
    step, agent, out, _ = make()
    step.observe(5, "x5", {}, (1, 3))
    step.receive_plan(3, 5, plan("p3"))
    step.receive_plan(1, 4, plan("late"))
    assert ("in_range", 5, (1, 3)) in agent.calls
    assert [c[1:] for c in agent.calls if c[0] == "hear"] == [(3, 5, ("claims", "p3")), (1, 4, ("claims", "late"))]
    assert step.plans == {}
