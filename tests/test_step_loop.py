"""The world's step loop without a graph: when steps end in lockstep and
realtime, control_timeout, lost-link UAVs, and the counts for the summary;
the results writer; the rejection log."""
import json

import pytest

from uav_search_world.step_loop import KINDS, StepLoop


def everything(loop, uavs):
    for i in uavs:
        for kind in KINDS:
            loop.arrive(kind, i)


def test_start_waits_for_the_agents_then_aborts_after_start_timeout():
    loop = StepLoop([1, 2], "lockstep", control_timeout=5.0, start_timeout=60.0, now=0.0)
    assert loop.poll_start(10.0, agents_ready=False) is None
    assert loop.poll_start(20.0, agents_ready=True) == "start"
    assert loop.poll_start(60.5, agents_ready=False) == "abort"


def test_lockstep_ends_a_step_when_everything_arrived_and_not_before():
    loop = StepLoop([1, 2], "lockstep", 5.0, 60.0, 0.0)
    loop.begin(0, now=0.0)
    everything(loop, [1])
    loop.arrive("estimate", 2)
    loop.arrive("plan", 2)
    assert loop.poll(1.0) is None                       # UAV 2's control is missing
    loop.arrive("control", 2)
    end = loop.poll(1.1)
    assert end.step == 0 and not end.timed_out and end.late == [] and end.missed_controls == []
    assert loop.missed_controls == 0 and loop.timeouts == 0


def test_a_crashed_uav_costs_one_timeout_not_one_per_step():
    loop = StepLoop([1, 2, 3], "lockstep", control_timeout=5.0, start_timeout=60.0, now=0.0)
    loop.begin(0, 0.0)
    everything(loop, [1, 2, 3])
    assert not loop.poll(0.1).timed_out
    loop.begin(1, 0.1)                                   # UAV 2 dies now
    everything(loop, [1, 3])
    assert loop.poll(5.0) is None                        # the deadline is 5.1
    end = loop.poll(5.2)
    assert end.timed_out and end.late == [2] and end.missed_controls == [2] and end.newly_lost == [2]
    assert loop.lost == {2}
    for k in range(2, 6):                                # not waited for again: each step ends at once
        loop.begin(k, 10.0 + k)
        everything(loop, [1, 3])
        end = loop.poll(10.0 + k)
        assert end is not None and not end.timed_out and end.missed_controls == [2] and end.newly_lost == []
    assert loop.timeouts == 1 and loop.missed_controls == 5
    loop.begin(6, 20.0)                                  # UAV 2 is back: awaited again from now on
    loop.arrive("estimate", 2)
    assert loop.lost == set() and loop.awaited() == [1, 2, 3]
    everything(loop, [1, 3])
    assert loop.poll(20.1) is None


def test_step_zero_waits_for_every_uav_and_declares_nobody_lost():
    loop = StepLoop([1, 2], "lockstep", 1.0, 60.0, 0.0)
    loop.lost = {2}                                      # even one lost before
    loop.begin(0, 0.0)
    everything(loop, [1])
    assert loop.awaited() == [1, 2] and loop.poll(0.5) is None
    end = loop.poll(1.5)
    assert end.timed_out and end.newly_lost == []


def test_realtime_ends_every_period_and_counts_missing_controls():
    loop = StepLoop([1, 2], "realtime", 5.0, 60.0, 0.0)
    loop.begin(0, 0.0)
    everything(loop, [1])
    assert loop.poll(0.5, period_elapsed=True) is None   # step 0 waits for everybody
    everything(loop, [2])
    assert loop.poll(0.6, period_elapsed=True) is not None
    loop.begin(1, 0.6)
    loop.arrive("control", 1)
    assert loop.poll(0.7, period_elapsed=False) is None
    end = loop.poll(1.1, period_elapsed=True)
    assert end.missed_controls == [2] and not end.timed_out and loop.missed_controls == 1


def test_bad_mode_is_refused():
    with pytest.raises(ValueError, match="mode"):
        StepLoop([1], "fast", 1.0, 1.0, 0.0)


def test_results_writer_keeps_every_step_on_disk_and_marks_the_outcome(tmp_path):
    from uav_search_world.results import ResultsWriter, outcome
    from uav_search_world.scenario import ScenarioParams, generate
    w = ResultsWriter(str(tmp_path), generate(3, ScenarioParams()))
    for k in range(3):
        w.record({"step": k, "invariant_violations": 0})
        lines = (tmp_path / "metrics.jsonl").read_text().splitlines()
        assert len(lines) == k + 1                       # flushed at once: a crash now loses nothing
    assert (tmp_path / "scenario.yaml").exists() and not (tmp_path / "summary.json").exists()
    w.finish(outcome({"steps": 3, "invariant_violations": 0}, "interrupted"))
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["status"] == "interrupted" and s["failed"] is True
    assert outcome({"invariant_violations": 0}, "completed")["failed"] is False
    assert outcome({"invariant_violations": 2}, "completed")["failed"] is True
    with pytest.raises(ValueError, match="status"):
        outcome({}, "fine")


def test_rejections_are_counted_per_reason_and_logged_without_flooding():
    from uav_search_agent.protocol.rejections import RejectionLog
    lines, now = [], [0.0]
    log = RejectionLog(lines.append, interval=5.0, clock=lambda: now[0])
    for k in range(40):                                  # a 20 Hz publisher for 2 s
        now[0] = k * 0.05
        log.reject("estimate", f"estimate for step {k + 10}, current step is {k}")
    assert len(lines) == 1                               # the first only; 39 counted quietly
    log.reject("estimate", "estimate from UAV 9, not in the fleet")     # a new reason is logged at once
    assert len(lines) == 2 and "(and 39 more estimate rejections since)" in lines[1]
    now[0] = 6.0
    log.reject("estimate", "estimate for step 99, current step is 7")   # 4 s after the last line: quiet
    now[0] = 7.0
    log.reject("estimate", "estimate for step 98, current step is 7")
    assert len(lines) == 3 and "step 98" in lines[2] and "(and 1 more" in lines[2]
    assert log.summary() == {"estimate": {"estimate for step #, current step is #": 42,
                                          "estimate from UAV #, not in the fleet": 1}}
