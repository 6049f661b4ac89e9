"""The world's mission without a graph (mission.py, inputs.py, results.mission_summary):
which inputs it accepts for step k from UAV i, the relay to the neighbours in
range, late estimates, the steps' end and the summary; and what the world's
modules import of the agent package."""
import json
import pkgutil
import subprocess
import sys

import pytest

from uav_search_world.inputs import StepInputs
from uav_search_world.link_faults import LinkFaultParams
from uav_search_world.mission import WorldMission
from uav_search_world.parameters import WorldNodeParams
from uav_search_world.scenario import ScenarioParams, generate
from uav_search_world.world import World
from uav_search_world.world_setup import WorldSetup


def test_an_input_names_its_uav_and_the_current_step_and_only_an_estimate_may_be_late():
    inputs = StepInputs([1, 2])
    assert "world at step 0" in inputs.refusal("control", 1, 0, 1)        # before step 0 began
    inputs.begin(3)
    for kind in ("control", "estimate", "plan"):
        assert inputs.refusal(kind, 1, 3, 1) is None
        assert inputs.refusal(kind, 1, 3, 2) == "on /uav1/ topics but names UAV 2"
        assert inputs.refusal(kind, 2, 4, 2) == f"UAV 2 {kind} for step 4, world at step 3"
    assert inputs.refusal("estimate", 1, 2, 1) is None and inputs.is_late(2)      # relayed, not counted
    assert inputs.refusal("control", 1, 2, 1) == "UAV 1 control for step 2, world at step 3"
    assert inputs.refusal("plan", 1, 2, 1) == "UAV 1 plan for step 2, world at step 3"
    inputs.close(4)
    assert inputs.refusal("control", 1, 4, 1) == "UAV 1 control for step 4, world at step 4"
    with pytest.raises(ValueError, match="kind"):
        inputs.refusal("observation", 1, 4, 1)


def test_a_second_control_for_the_step_replaces_the_first_and_the_step_counts_each_uav_once():
    inputs = StepInputs([1, 2])
    inputs.begin(0)
    assert not inputs.control(1, 0.1) and not inputs.control(1, -0.1)
    assert inputs.control(2, 0.0) and inputs.controls == {1: -0.1, 2: 0.0}
    assert not inputs.estimate(2, b"a") and not inputs.estimate(2, b"b") and inputs.estimate(1, b"c")
    inputs.begin(1)
    assert inputs.controls == {} and inputs.estimates == {}


class Logger:
    def __init__(self):
        self.lines = []

    def warning(self, line):
        self.lines.append(line)

    error = warning


class Port:
    """What the node does with the mission's calls, kept for the test."""

    def __init__(self):
        self.ready, self.began, self.copies, self.ended, self.log = False, [], [], None, Logger()
        self.notices = []

    def agents_ready(self):
        return self.ready

    def missing_agents(self):
        return [] if self.ready else [2]

    def step_began(self, start):
        self.began.append(start)

    def relay(self, copies):
        self.copies += copies

    def notify(self, notices):
        self.notices += notices

    def publish_metrics(self, rec):
        pass

    def mission_ended(self, summary):
        self.ended = summary

    def get_logger(self):
        return self.log


def fake_record(k, certified=False, area=100.0):
    """A step's record with what the summary reads (truth.step_metrics has more)."""
    return {"step": k, "time": k * 0.5, "unexplored_area": area, "unexplored_area_max": area, "certified": certified,
            "targets_detected": 0, "targets_known_by_all": 0, "invariant_violations": 0}


class Measurer:
    """The metrics child's stand-in: a record of every step whose estimates came
    (``certify_at``: certified from that step on), counts its jobs."""

    def __init__(self, certify_at=None):
        self.jobs, self.closed, self.certify_at = [], False, certify_at

    def call(self, job):
        self.jobs.append(job)
        k, messages = job[0], job[1]
        if not messages:
            return None, None, [], []
        certified = self.certify_at is not None and k >= self.certify_at
        return fake_record(k, certified, 0.0 if certified else 100.0), None, [], []

    def close(self):
        self.closed = True


class Clock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


def mission(tmp_path, uavs=3, steps=3, measurer=None, **params):
    """A lockstep mission of ``steps`` steps on a generated scenario, the UAVs 1..uavs."""
    scenario = generate(5, ScenarioParams(uav_count=uavs))
    p = WorldNodeParams(duration=steps * 0.5, keystore="keys", output_dir=str(tmp_path), **params)
    setup = WorldSetup(p, None, LinkFaultParams(), None, scenario, World(scenario))
    port, measurer, clock = Port(), measurer or Measurer(), Clock()
    return WorldMission(setup, measurer, port, "m-1", clock), port, measurer, clock


def send_all(m, step, uavs, skip=()):
    """Each UAV's estimate, plan and control for ``step``, in that order, as an agent sends them."""
    for i in (i for i in uavs if i not in skip):
        assert all(m.admits(kind, i, step, i) for kind in ("estimate", "plan", "control"))
        m.estimate(i, step, b"e%d" % i, 0.0)
        m.plan(i, b"p%d" % i, 0.0)
        m.control(i, 0.0)


def test_a_lockstep_mission_relays_to_the_neighbours_advances_and_sums_up(tmp_path):
    m, port, measurer, clock = mission(tmp_path)
    m.tick()
    assert not m.loop.started and not port.began            # the agents are not up
    port.ready = True
    m.tick()
    start = port.began[-1]
    assert start.step == 0 and sorted(start.observations) == [1, 2, 3] and start.links == m.links != []
    assert all(start.observations[i].uav_id == i for i in (1, 2, 3))
    assert not m.admits("control", 1, 1, 1) and m.rejections.last == ("control", "UAV 1 control for step 1, "
                                                                                  "world at step 0")
    send_all(m, 0, [1, 2, 3])
    assert [s.step for s in port.began] == [0, 1]           # everything in: step 1 began at once
    expected = sorted((r, ("estimate", b"e%d" % i)) for a, b, _ in start.links for i, r in ((a, b), (b, a)))
    assert sorted(c for c in port.copies if c[1][0] == "estimate") == expected
    assert m.world.step_index == 1 and len(measurer.jobs) == 0          # step 0 held until step 1's are in
    port.copies.clear()
    assert m.admits("estimate", 2, 0, 2)                    # late: relayed, but not counted for step 1
    m.estimate(2, 0, b"late", 0.0)
    assert m.estimates == {} and any(c[1] == ("estimate", b"late") for c in port.copies)
    send_all(m, 1, [1, 2, 3], skip=[3])                     # UAV 3 silent: step 1 waits...
    assert m.world.step_index == 1
    clock.now = 10.0                                        # ...until control_timeout
    m.tick()
    assert m.world.step_index == 2 and m.loop.lost == {3}
    assert any("UAV(s) [3] lost-link" in line for line in port.log.lines)
    send_all(m, 2, [1, 2])                                  # 3 is no longer waited for
    assert m.finished and measurer.closed and [job[0] for job in measurer.jobs] == [0, 1, 2]
    s = port.ended
    assert s["status"] == "completed" and s["failed"] is False
    assert s["missed_controls_by_uav"] == {"3": 2} and s["control_timeouts"] == 1 and s["lost_link"] == [3]
    assert s["mission_id"] == "m-1" and s["mode"] == "lockstep" and s["rejections"]["control"]
    assert json.loads((tmp_path / "summary.json").read_text())["missed_controls"] == 2
    assert not m.admits("control", 1, 3, 1)                # finished: nothing more is accepted


def test_an_abort_before_step_zero_still_writes_the_summary(tmp_path):
    m, port, measurer, clock = mission(tmp_path, start_timeout=1.0)
    clock.now = 2.0
    m.tick()
    assert m.finished and port.ended["status"] == "aborted" and port.ended["failed"] is True
    assert port.ended["steps"] == 0 and any("start_timeout" in line for line in port.log.lines)
    assert any("UAV(s) 2 never published" in line and "exits 2" in line for line in port.log.lines)


def test_the_world_imports_neither_the_planners_nor_the_estimator_nor_the_agent():
    """Every module of the world, the node too (the metrics child, ros/metrics_child.py,
    decodes estimates in its own process: it alone needs the estimate stream)."""
    import uav_search_world
    names = [f"uav_search_world.{m.name}" for m in pkgutil.iter_modules(uav_search_world.__path__)]
    assert "uav_search_world.world_node" in names and "uav_search_world.mission" in names
    code = ("import importlib, sys\n"
            f"for n in {names!r}: importlib.import_module(n)\n"
            "print(sorted(m for m in sys.modules if m.split('.')[:2] in (['uav_search_agent', 'planning'], "
            "['uav_search_agent', 'estimation'], ['uav_search_agent', 'agent'])))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]", out.stdout


def test_a_step_flown_but_never_measured_makes_the_mission_incomplete_and_names_the_absent(tmp_path):
    from uav_search_tools.progress import human_summary
    m, port, measurer, clock = mission(tmp_path, steps=4)
    port.ready = True
    m.tick()
    send_all(m, 0, [1, 2, 3])
    for i in (1, 2, 3):                          # step 1: the plans and controls, no estimate reaches the world
        m.plan(i, b"p", 0.0)
        m.control(i, 0.0)
    clock.now = 10.0                             # step 1 ends on control_timeout, nobody lost
    m.tick()
    send_all(m, 2, [1, 2])                       # UAV 3 silent in step 2
    clock.now = 20.0
    m.tick()
    assert m.loop.lost == {3}
    send_all(m, 3, [3, 1, 2])                    # UAV 3 is back: logged, awaited again
    assert any("UAV 3 back from lost-link" in line for line in port.log.lines)
    s = port.ended
    assert s["status"] == "completed" and s["failed"] is True and s["complete"] is False
    assert (s["unmeasured_steps"], s["first_unmeasured_step"], s["steps_flown"]) == (1, 1, 4)
    assert s["absent_uavs"] == {"3": "no control in 25% of the steps (lost-link in 0%)"}
    text = human_summary(s)
    assert "(FAILED, INCOMPLETE)" in text.splitlines()[0] and "1 of 4 steps flown never measured" in text
    assert "UAV 3 absent" in text and "all by" not in text and "ended: duration reached" in text


def test_stop_when_certified_ends_the_mission_completed_at_the_first_certified_step(tmp_path):
    m, port, measurer, clock = mission(tmp_path, steps=10, measurer=Measurer(certify_at=2), stop_when_certified=True)
    port.ready = True
    m.tick()
    for k in range(3):
        send_all(m, k, [1, 2, 3])
    s = port.ended
    assert m.finished and s["status"] == "completed" and s["failed"] is False and s["complete"] is True
    assert s["steps"] == 3 and s["time_to_certify"] == 1.0 and s["reason"] == "certified at 1 s (stop_when_certified)"


def test_a_full_disk_ends_the_mission_aborted_with_the_path_and_keeps_whole_lines(tmp_path, monkeypatch):
    import errno
    from uav_search_agent import durable_files
    m, port, measurer, clock = mission(tmp_path, steps=10)
    whole, metrics_fd = durable_files._write_all, m.writer._metrics.fd

    def fills_up(fd, data):                       # the third metrics line meets a full disk half way
        if fd == metrics_fd and len(m.records) >= 3:
            durable_files.os.write(fd, data[:len(data) // 2])
            raise OSError(errno.ENOSPC, "No space left on device")
        whole(fd, data)
    monkeypatch.setattr(durable_files, "_write_all", fills_up)
    port.ready = True
    m.tick()
    for k in range(5):                            # it ends once the metrics thread met the full disk
        for i in (1, 2, 3):
            if m.admits("estimate", i, k, i):
                m.estimate(i, k, b"e", 0.0)
            if m.admits("plan", i, k, i) and m.admits("control", i, k, i):
                m.plan(i, b"p", 0.0)
                m.control(i, 0.0)
        m.metrics.settle()
    m.tick()
    path = tmp_path / "metrics.jsonl"
    s = port.ended
    assert m.finished and s["status"] == "aborted" and s["failed"] is True
    assert s["reason"] == f"No space left on device writing {path}"
    assert [json.loads(line)["step"] for line in path.read_text().splitlines()] == [0, 1]
    assert json.loads((tmp_path / "summary.json").read_text())["reason"] == s["reason"]
    assert any("mission aborted: No space left" in line for line in port.log.lines)
