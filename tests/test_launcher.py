"""The launcher: world + 4 agent processes on real DDS give the same per-step
metrics as the in-process runner for the same seed, and stop cleanly."""
import json
import os
import signal
import subprocess
import time


from test_ros_run import resolve

KEYS = ["step", "unexplored_area", "unexplored_area_per_cone", "target_set_area", "uncertainty",
        "targets_detected", "targets_known_by_all", "invariant_violations", "unexplored_area_max", "certified"]


def read_jsonl(path):
    with open(path) as f:
        return [json.loads(line) for line in f]


def test_multiprocess_run_equals_the_in_process_runner(tmp_path):
    from uav_search_tools.runner import MissionParams, paper_scenario, run
    out = tmp_path / "mp"
    r = subprocess.run([resolve("uav_search_tools", "start"), "--seed", "2", "--duration", "12", "--out", str(out)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr + r.stdout
    multi = read_jsonl(out / "metrics.jsonl")
    records, _, _ = run(paper_scenario(2), MissionParams(duration=12.0))
    assert len(multi) == len(records) == 24
    for a, b in zip(multi, records):
        for k in KEYS:
            # identical: the same code on the same inputs; sets cross DDS as exact WKB
            assert a[k] == b[k], (a["step"], k, a[k], b[k])
    summary = json.loads((out / "summary.json").read_text())
    assert summary["invariant_violations"] == 0 and summary["rejections"] == {}
    assert summary["status"] == "completed" and summary["failed"] is False
    assert "mission completed (ok)" in r.stdout and "invariant violations: 0" in r.stdout       # the human summary
    assert (out / "map.png").exists() and (out / "curves.png").exists()
    for name, agent in summary["agents"].items():   # each agent's step, from its observation on
        ph = agent["step_phases_ms"]
        assert ph["estimate_out"]["count"] == ph["planned"]["count"] == 24 and agent["late_fused"] == 0, (name, agent)
        assert 0 < ph["estimate_out"]["median"] <= ph["fused"]["median"] <= ph["planned"]["median"], (name, ph)
    for kind in ("estimate", "plan"):      # the benchmark's relay figures are measured
        held = summary["relay_hold_ms"][kind]
        assert 0 < held["median"] <= held["p99"] and held["count"] > 0, held
    for log in out.glob("*.log"):          # no timeouts, no rejections: every message on time
        assert "WARN" not in log.read_text(), log.read_text()


def test_multiprocess_cover_planner_equals_the_in_process_runner(tmp_path):
    """The same with the cover planner (its plans carry 64 inputs): 20 steps."""
    from uav_search_tools.runner import MissionParams, paper_scenario, run
    out = tmp_path / "cover"
    r = subprocess.run([resolve("uav_search_tools", "start"), "--seed", "4", "--duration", "10", "--planner", "cover",
                        "--out", str(out)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr + r.stdout
    multi = read_jsonl(out / "metrics.jsonl")
    records, _, _ = run(paper_scenario(4), MissionParams(duration=10.0, planner="cover"))
    assert len(multi) == len(records) == 20
    for a, b in zip(multi, records):
        for k in KEYS + ["uav_states"]:
            assert a[k] == b[k], (a["step"], k, a[k], b[k])
    assert json.loads((out / "summary.json").read_text())["rejections"] == {}


def _start(out, *extra, duration=600, **popen):
    # a background job of a non-interactive shell ignores SIGINT: the launcher gets the default, as from a terminal
    return subprocess.Popen([resolve("uav_search_tools", "start"), "--duration", str(duration), "--out", str(out),
                             *extra], start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL), **popen)


def _children_once_up(out, p, steps=3):
    """PIDs of this launcher's nodes (world and agents), once ``steps`` steps are on disk."""
    metrics = out / "metrics.jsonl"
    deadline = time.monotonic() + 120
    while not (metrics.exists() and len(metrics.read_text().splitlines()) >= steps):
        assert time.monotonic() < deadline and p.poll() is None
        time.sleep(0.2)
    kids = subprocess.run(["pgrep", "-P", str(p.pid)], capture_output=True, text=True).stdout.split()
    assert len(kids) == 5, kids
    return [int(k) for k in kids]


def _alive(pid):
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(")")[-1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def _wait_gone(pids, timeout=30):
    deadline = time.monotonic() + timeout
    while any(_alive(k) for k in pids):
        assert time.monotonic() < deadline, f"left running: {[k for k in pids if _alive(k)]}"
        time.sleep(0.2)


def _interrupted_results(out):
    summary = json.loads((out / "summary.json").read_text())
    records = read_jsonl(out / "metrics.jsonl")
    assert summary["status"] == "interrupted" and summary["failed"] is True
    assert summary["steps"] == len(records) >= 3 and [r["step"] for r in records] == list(range(len(records)))
    for log in out.glob("*.log"):
        assert "Traceback" not in log.read_text(), log.read_text()
    return summary


def test_interrupt_twice_stops_every_process_and_keeps_the_results(tmp_path):
    out = tmp_path / "int"
    p = _start(out, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    kids = _children_once_up(out, p)
    os.killpg(p.pid, signal.SIGINT)
    os.killpg(p.pid, signal.SIGINT)                       # an impatient user
    stdout, err = p.communicate(timeout=60)
    assert p.returncode == 130 and "Traceback" not in err
    _wait_gone(kids, timeout=1)
    _interrupted_results(out)
    assert "mission interrupted (FAILED)" in stdout


def _uav3(kids):
    return next(k for k in kids if "uav_id:=3" in open(f"/proc/{k}/cmdline").read().replace("\0", " "))


def test_a_crashed_agent_is_restarted_and_the_mission_completes(tmp_path):
    out = tmp_path / "crash"
    p = _start(out, duration=30, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    kids = _children_once_up(out, p)
    os.kill(_uav3(kids), signal.SIGKILL)
    stdout, err = p.communicate(timeout=120)
    assert p.returncode == 0, err + stdout
    assert "uav3 killed by SIGKILL; restarting it" in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["steps"] == 60 and summary["invariant_violations"] == 0
    assert summary["restarts"]["uav3"] == 1 and sum(summary["restarts"].values()) == 1
    assert summary["agents"]["uav3"]["last_step"] == 59          # the new uav3 flew to the end


def test_a_killed_launcher_takes_its_nodes_along_and_the_world_keeps_the_results(tmp_path):
    p = _start(tmp_path / "orphans", stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    kids = _children_once_up(tmp_path / "orphans", p)
    p.kill()                                   # SIGKILL: the launcher cannot clean up itself
    p.wait()
    _wait_gone(kids)                           # they got SIGTERM from the kernel (PR_SET_PDEATHSIG)
    _interrupted_results(tmp_path / "orphans")


def _wait_for_step(out, step, p, timeout=120):
    metrics = out / "metrics.jsonl"
    deadline = time.monotonic() + timeout
    while not (metrics.exists() and len(metrics.read_text().splitlines()) > step):
        assert time.monotonic() < deadline and p.poll() is None
        time.sleep(0.05)


def _probe(domain):
    """A node on the launcher's ROS domain that records the steps the world began
    (/world/communication_graph) and, per UAV, the steps it published a control for."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from uav_search_agent.ros.qos import STEP
    from uav_search_msgs.msg import CommunicationGraph, ControlCommand
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("probe", context=ctx)
    began, controls = [-1], {i: set() for i in range(1, 5)}
    node.create_subscription(CommunicationGraph, "/world/communication_graph", lambda m: began.append(m.step), STEP)
    for i in controls:
        node.create_subscription(ControlCommand, f"/uav{i}/control", lambda m, i=i: controls[i].add(m.step), STEP)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    return ex, began, controls


def test_a_stalled_agent_in_realtime_costs_only_its_own_controls(tmp_path):
    """UAV 3 stopped (SIGSTOP) while the world begins 10 steps in realtime: the
    world flies on without it and counts UAV 3's controls of those steps as missed;
    the others go on publishing controls (they wait for UAV 3 at most 0.6 T) and
    miss fewer; once resumed, UAV 3 flies to the end. The stall is measured in the
    world's steps, seen on its topics, not in seconds: a busy machine only makes
    it last longer."""
    import rclpy
    from helpers import spin_until
    out = tmp_path / "stall"
    p = _start(out, "--mode", "realtime", "--no-figures", duration=12, stdout=subprocess.PIPE,
               stderr=subprocess.PIPE, text=True)
    first = p.stdout.readline()                            # "start: ..., ROS_DOMAIN_ID=<d>, results in ..."
    ex, began, controls = _probe(int(first.split("ROS_DOMAIN_ID=")[1].split(",")[0]))
    try:
        spin_until(ex, lambda: began[-1] >= 4 or p.poll() is not None, 120)
        victim = _uav3(_children_once_up(out, p))
        os.kill(victim, signal.SIGSTOP)
        stopped_at = began[-1]
        try:      # fails if a step waits for UAV 3
            spin_until(ex, lambda: began[-1] >= stopped_at + 10 or p.poll() is not None, 60)
        finally:
            os.kill(victim, signal.SIGCONT)
        assert began[-1] >= stopped_at + 10, (stopped_at, began[-1])
        spin_until(ex, lambda: p.poll() is not None, 120)
        stdout, err = p.communicate(timeout=60)
    finally:
        ctx = ex.context
        ex.shutdown()
        rclpy.try_shutdown(context=ctx)
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGINT)
            p.communicate(timeout=60)
    assert p.returncode == 0, err + stdout
    s = json.loads((out / "summary.json").read_text())
    missed = {int(k): v for k, v in s["missed_controls_by_uav"].items()}
    assert s["status"] == "completed" and s["steps"] == 24 and s["invariant_violations"] == 0
    # of the 10 steps begun while UAV 3 was stopped, all but the last and those this probe
    # heard of late (up to 3: 1.5 s) began after it stopped and ended before it resumed
    assert missed.get(3, 0) >= 6, missed
    stalled = set(range(stopped_at + 1, stopped_at + 10))
    for i in (1, 2, 4):                # the others flew on through the stall: it cost them no more than load does
        assert controls[i] & stalled and missed.get(i, 0) < missed[3], (i, sorted(controls[i]), missed)
    assert s["agents"]["uav3"]["last_step"] == 23                  # UAV 3 caught up


def test_a_stalled_agent_in_lockstep_costs_one_timeout_and_is_counted(tmp_path):
    out = tmp_path / "stall"
    p = _start(out, "--control-timeout", "1.0", "--wait-timeout", "0.5", "--no-figures", duration=10,
               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    kids = _children_once_up(out, p)
    victim = _uav3(kids)
    os.kill(victim, signal.SIGSTOP)
    time.sleep(3.0)                    # the stall itself
    os.kill(victim, signal.SIGCONT)
    stdout, err = p.communicate(timeout=120)
    assert p.returncode == 0, err + stdout
    s = json.loads((out / "summary.json").read_text())
    missed = {int(k): v for k, v in s["missed_controls_by_uav"].items()}
    assert s["status"] == "completed" and s["invariant_violations"] == 0 and s["steps"] == 20
    assert 1 <= s["control_timeouts"] <= 2 and missed.get(3, 0) >= 1
    assert sum(v for k, v in missed.items() if k != 3) == 0, missed


def test_a_wall_limit_stops_the_mission_and_keeps_the_results(tmp_path):
    out = tmp_path / "limit"
    p = _start(out, "--wall-limit", "14", "--no-figures", stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    stdout, err = p.communicate(timeout=120)
    assert p.returncode == 1 and "--wall-limit 14 s reached; stopping every node" in err, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and 0 < summary["steps"] < 1200 and summary["launcher_wall_time"] >= 14


def test_a_recorder_that_closed_its_recording_but_hangs_is_stopped_not_waited_for(tmp_path):
    """start: once the recording is closed (rosbag2's metadata.yaml, written last), a recorder
    process still there ``linger`` s later is stopped and counts as done (exit 0); one that has not
    closed it is waited for until the timeout (None)."""
    from uav_search_tools.processes import ProcessGroup
    from uav_search_tools.start import _wait_for_recorder
    bag = tmp_path / "recording"
    bag.mkdir()
    group = ProcessGroup(dict(os.environ))
    group.start("recorder", ["sleep", "60"])
    assert _wait_for_recorder(group, str(bag), timeout=1.5, linger=0.5) is None      # not closed: waited for
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    assert _wait_for_recorder(group, str(bag), timeout=20.0, linger=0.5) == 0
    assert group.procs["recorder"].poll() is not None                                  # and it was stopped
