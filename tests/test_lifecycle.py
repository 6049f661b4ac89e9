"""The fleet's life cycle: agents leave when the world is gone or is another
mission's; the launcher loses a UAV it does not restart and flies on; a bad
set-up is one line and exit code 2, never a traceback."""
import json
import os
import signal
import subprocess
import time

import pytest

from test_launcher import _children_once_up, _start, _uav3
from test_ros_run import _mission_yaml, resolve
from uav_search_agent.world_watch import WorldWatch


# --- WorldWatch, ROS-free ------------------------------------------------------------------
def _until(watch, t0, t1, step, waiting=False, checked=True):
    """Check every 0.25 s from t0 to t1; the first Leave, or None."""
    for n in range(int((t1 - t0) / 0.25) + 1):
        if (leave := watch.check(t0 + 0.25 * n, step, waiting, checked)) is not None:
            return leave
    return None


def test_the_watch_leaves_after_the_worlds_silence_only():
    w = WorldWatch(10.0, "m1", now=0.0)
    assert all(w.check(t * 0.25, None, True, True) is None for t in range(200))   # a world waits: stay
    assert all(w.check(50 + t * 0.25, t // 8, False, True) is None for t in range(80))  # steps go on
    t = 69.75                                                     # step 9 began at 68 s, then silence
    while (leave := w.check(t, 9, False, True)) is None:
        t += 0.25
    assert 78.0 < t <= 78.25 and leave.code == 1 and "since step 9" in leave.reason, t


def test_the_watch_does_not_count_the_time_its_own_process_was_stopped():
    w = WorldWatch(10.0, "m1", now=0.0)
    assert _until(w, 0.25, 5.0, 3) is None                        # step 3, then 5 s of silence
    assert w.check(500.0, 3, False, True) is None                 # SIGSTOPped for minutes: not the world's silence
    t = 500.0
    while t < 504.0:                                              # running again: 5 s + 4 s of silence
        t += 0.25
        assert w.check(t, 3, False, True) is None, t
    while w.check(t, 3, False, True) is None:
        t += 0.25
    assert 505.0 < t <= 505.5, t


def test_without_a_world_the_watch_leaves_and_another_missions_keystore_is_a_setup_error():
    w = WorldWatch(2.0, "m1", now=0.0)
    leave = _until(w, 0.25, 10.0, None, checked=False)
    assert leave.code == 1 and "no world on the graph" in leave.reason and w.t_checked == 2.25
    w = WorldWatch(10.0, "m1", now=0.0)
    w.foreign_mission("m1", 0.1)                                   # its own mission: a forgery, rejected elsewhere
    w.foreign_mission("m2", 0.2)
    assert w.check(0.2 + 10.0, None, True, False) is None            # the genuine one may still come
    leave = w.check(0.25 + 10.0, None, True, False)
    assert leave.code == 2 and "keystore is of mission m1, the world's mission is m2" in leave.reason
    w = WorldWatch(10.0, "m1", now=0.0)
    w.foreign_mission("m2", 0.0)
    assert w.check(0.25 + 10.0, None, True, True) is None            # the genuine one verified too


# --- nodes started by hand (ros2 run) ---------------------------------------------------------
def _node(exe, *params, ns=None):
    argv = [exe, "--ros-args", "--params-file", _mission_yaml(), *[a for p in params for a in ("-p", p)],
            *(["-r", f"__ns:={ns}"] if ns else [])]
    return subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)


def _wait_exit(p, timeout):
    try:
        return p.communicate(timeout=timeout)[0]
    finally:
        if p.poll() is None:
            p.kill()
            p.communicate()


def test_agents_leave_within_the_timeout_once_the_world_is_killed(tmp_path, keystore):
    out = tmp_path / "out"
    world = _node(resolve("uav_search_world", "world"), "fleet:=[1, 2]", "scenario.uav_count:=2",
                  f"output_dir:={out}", f"keystore:={keystore}")
    agents = [_node(resolve("uav_search_agent", "agent"), "fleet:=[1, 2]", f"uav_id:={i}", f"keystore:={keystore}",
                    "world_silence_timeout:=3.0", ns=f"/uav{i}") for i in (1, 2)]
    try:
        metrics, deadline = out / "metrics.jsonl", time.monotonic() + 90
        while not (metrics.exists() and len(metrics.read_text().splitlines()) >= 3):
            assert time.monotonic() < deadline and all(p.poll() is None for p in (world, *agents))
            time.sleep(0.1)
        world.kill()
        t_killed = time.monotonic()
        texts = [_wait_exit(a, 30) for a in agents]
        took = time.monotonic() - t_killed
    finally:
        for p in (world, *agents):
            if p.poll() is None:
                p.kill()
        world.communicate()
    for a, text in zip(agents, texts):
        assert a.returncode == 1 and "no observation from the world for 3 s" in text and "Traceback" not in text, text
    assert took < 3.0 + 15.0, took              # the timeout, and an agent's shutdown on a busy machine


def test_an_agent_started_without_a_world_leaves(keystore):
    agent = _node(resolve("uav_search_agent", "agent"), "uav_id:=2", f"keystore:={keystore}",
                  "world_silence_timeout:=2.0", ns="/uav2")
    text = _wait_exit(agent, 60)
    assert agent.returncode == 1 and "no world on the graph for 2 s" in text and "Traceback" not in text, text


def test_an_agent_with_another_missions_keystore_exits_2_naming_the_mismatch(tmp_path, keystore):
    from uav_search_agent.protocol.signing import create_keystore, read_mission_id
    other = str(tmp_path / "other")
    create_keystore(other, [1, 2])
    world = _node(resolve("uav_search_world", "world"), "fleet:=[1, 2]", "scenario.uav_count:=2",
                  f"output_dir:={tmp_path / 'out'}", f"keystore:={keystore}")
    agent = _node(resolve("uav_search_agent", "agent"), "fleet:=[1, 2]", "uav_id:=2", f"keystore:={other}",
                  "world_silence_timeout:=3.0", ns="/uav2")
    try:
        text = _wait_exit(agent, 60)
    finally:
        world.send_signal(signal.SIGINT)
        _wait_exit(world, 30)
    want = f"keystore is of mission {read_mission_id(other)}, the world's mission is {read_mission_id(keystore)}"
    assert agent.returncode == 2 and want in text and "Traceback" not in text, text


# --- the launcher ----------------------------------------------------------------------------
def test_without_restart_a_killed_agent_is_a_uav_lost_and_the_mission_flies_to_its_end(tmp_path):
    out = tmp_path / "lost"
    p = _start(out, "--no-restart", "--no-figures", duration=20, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
               text=True)
    os.kill(_uav3(_children_once_up(out, p)), signal.SIGKILL)
    stdout, err = p.communicate(timeout=300)
    assert p.returncode == 0, err + stdout
    assert "uav3 lost: killed by SIGKILL, not restarted (--no-restart); the fleet flies on" in err, err
    assert "UAV lost: uav3 (killed by SIGKILL" in stdout
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "completed" and s["steps"] == 40 and s["invariant_violations"] == 0
    assert s["restarts"] == {"uav1": 0, "uav2": 0, "uav3": 0, "uav4": 0}       # what happened, not the budget
    assert list(s["lost_uavs"]) == ["uav3"] and s["agents"]["uav1"]["last_step"] == 39


def test_a_killed_world_leaves_a_summary_rebuilt_from_its_metrics_marked_aborted(tmp_path):
    """kill -9 of the world under the launcher: the agents leave (world_silence_timeout), and
    the launcher writes summary.json from every whole line of metrics.jsonl: aborted, not complete."""
    out = tmp_path / "world-killed"
    p = _start(out, "--no-figures", duration=600, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    kids = _children_once_up(out, p, steps=6)
    world = next(k for k in kids if "uav_id:=" not in open(f"/proc/{k}/cmdline").read())
    os.kill(world, signal.SIGKILL)
    stdout, err = p.communicate(timeout=120)
    s = json.loads((out / "summary.json").read_text())
    lines = (out / "metrics.jsonl").read_text().splitlines()
    assert p.returncode == 1 and s["status"] == "aborted" and s["failed"] and s["complete"] is False, err
    assert s["rebuilt_from"] == "metrics.jsonl" and s["steps"] == len(lines) >= 6 and "SIGKILL" in err, err
    assert "without writing its summary" in s["reason"] and "FAILED" in stdout


def test_an_agent_refusing_its_parameters_is_not_restarted_and_all_lost_is_aborted(tmp_path):
    out = tmp_path / "bad"
    r = subprocess.run([resolve("uav_search_tools", "start"), "--uavs", "2", "--wait-timeout", "1e9", "--duration",
                        "10", "--no-figures", "--out", str(out)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert r.stderr.count("lost: exited with code 2, a set-up error is not restarted: ") == 2, r.stderr
    assert "wait_timeout" in r.stderr and "restarting" not in r.stderr
    assert "every UAV is lost; stopping the mission (aborted)" in r.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "aborted" and s["failed"] is True and sum(s["restarts"].values()) == 0


def test_a_restarted_agent_catches_up_with_the_world_in_realtime(tmp_path):
    """UAV 3 stopped for 8 s of a realtime mission (16 steps of backlog queued),
    then resumed: it joins at the world's current step; its controls of stale
    steps are not sent, so the world rejects at most a few."""
    out = tmp_path / "catch"
    p = _start(out, "--mode", "realtime", "--no-figures", duration=20, stdout=subprocess.PIPE,
               stderr=subprocess.PIPE, text=True)
    victim = _uav3(_children_once_up(out, p, steps=4))
    os.kill(victim, signal.SIGSTOP)
    time.sleep(8.0)                        # the stall itself (not a synchronisation)
    os.kill(victim, signal.SIGCONT)
    stdout, err = p.communicate(timeout=300)
    assert p.returncode == 0, err + stdout
    s = json.loads((out / "summary.json").read_text())
    assert s["agents"]["uav3"]["last_step"] == 39, s["agents"]["uav3"]
    missed = {int(k): v for k, v in s["missed_controls_by_uav"].items()}
    assert missed.get(3, 0) <= 16 + 6, (missed, s["rejections"])          # the stall's steps, and a few to catch up


# --- bad set-ups: one line, exit 2 -------------------------------------------------------------
def _params_file(tmp_path, text):
    path = tmp_path / "params.yaml"
    path.write_text(text)
    return str(path)


def _mission_with(tmp_path, old, new):
    text = open(_mission_yaml()).read()
    assert old in text
    return _params_file(tmp_path, text.replace(old, new))


BAD_SETUPS = {
    "duration inf": (lambda t: ["--duration", "inf"], "--duration must be a number of seconds in [0.001, 1e+06]"),
    "duration 1e12": (lambda t: ["--duration", "1e12"], "got 1e+12"),
    "missing output dir": (lambda t: ["--out", "/proc/no/such/dir"], "output directory /proc/no/such/dir"),
    "invalid YAML": (lambda t: ["--params-file", _params_file(t, "/**:\n  ros__parameters:\n    seed: [1,\n")],
                     "params.yaml:4:1: invalid YAML"),
    "partial params file": (lambda t: ["--params-file", _params_file(t, "/**:\n  ros__parameters:\n    seed: 3\n")],
                            "lacks parameter(s) that preset paper sets"),
    "control_timeout soon": (lambda t: ["--params-file", _mission_with(t, "control_timeout: 5.0",
                                                                       "control_timeout: soon")],
                             "control_timeout must be a finite number, got 'soon'"),
    "wait_timeout list": (lambda t: ["--params-file", _mission_with(t, "wait_timeout: 2.0", "wait_timeout: [1, 2]")],
                          "wait_timeout must be a finite number, got [1, 2]"),
}


@pytest.mark.parametrize("case", sorted(BAD_SETUPS))
def test_a_bad_setup_is_one_line_and_exit_2(tmp_path, case):
    argv, reason = BAD_SETUPS[case]
    r = subprocess.run([resolve("uav_search_tools", "start"), *argv(tmp_path), "--out", str(tmp_path / "o")]
                       if "--out" not in argv(tmp_path) else [resolve("uav_search_tools", "start"), *argv(tmp_path)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and reason in r.stderr and r.stderr.count("\n") == 1, r.stderr
    assert "Traceback" not in r.stderr + r.stdout


def test_a_read_only_output_dir_is_one_line_and_exit_2(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    if os.access(ro, os.W_OK):
        pytest.skip("running as root: a read-only mode does not stop writes")
    r = subprocess.run([resolve("uav_search_tools", "start"), "--out", str(ro / "x")], capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 2 and "output directory" in r.stderr and "Permission denied" in r.stderr, r.stderr
    assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr


@pytest.mark.parametrize("package, executable", [("uav_search_agent", "agent"), ("uav_search_world", "world")])
def test_ros_run_of_a_node_with_a_bad_parameter_file_is_one_line_and_exit_2(tmp_path, keystore, package, executable):
    bad = _params_file(tmp_path, open(_mission_yaml()).read().replace("control_timeout: 5.0", "control_timeout: soon")
                       .replace("wait_timeout: 2.0", "wait_timeout: soon"))
    r = subprocess.run([resolve(package, executable), "--ros-args", "--params-file", bad, "-p",
                        f"keystore:={keystore}"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "Traceback" not in r.stderr, r.stderr
    assert ("control_timeout" if executable == "world" else "wait_timeout") in r.stderr, r.stderr


# --- NEEDS THE "tasks" ALLOCATION (issue 16) AND --stop-when-certified ("endings") -----------
def _has_stop_when_certified():
    r = subprocess.run([resolve("uav_search_tools", "start"), "--help"], capture_output=True, text=True, timeout=60)
    return "--stop-when-certified" in r.stdout


@pytest.mark.skipif(not _has_stop_when_certified(), reason="needs start --stop-when-certified (issue 16 item 4)")
def test_the_fleet_certifies_after_one_uav_is_killed_and_another_stopped_for_good(tmp_path):
    """Issue 16: kill -9 of UAV 3 (restart off) and SIGSTOP of UAV 2 for good, 4 UAVs on a
    150 m x 150 m region with the cover planner: the two left take over their lanes and the
    mission certifies (the task allocation, planning/tasks.py)."""
    from uav_search_world.scenario import ScenarioParams, generate
    small = generate(5, ScenarioParams(region=(0.0, 0.0, 150.0, 150.0), uav_start_region=(0.0, 0.0, 150.0, 150.0),
                                       obstacle_count=2, target_count=3, uav_count=4))
    small.save(str(tmp_path / "small.yaml"))
    out = tmp_path / "certify"
    p = _start(out, "--planner", "cover", "--no-restart", "--scenario-file", str(tmp_path / "small.yaml"),
               "--stop-when-certified", "--no-figures", "--control-timeout", "1.0", "--wait-timeout", "0.5",
               duration=1200, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    kids = _children_once_up(out, p, steps=10)
    uav = {int(open(f"/proc/{k}/cmdline").read().split("uav_id:=")[1].split("\0")[0]): k
           for k in kids if "uav_id:=" in open(f"/proc/{k}/cmdline").read()}
    os.kill(uav[3], signal.SIGKILL)
    os.kill(uav[2], signal.SIGSTOP)
    try:
        stdout, err = p.communicate(timeout=1800)
    finally:
        if _alive_pid(uav[2]):
            os.kill(uav[2], signal.SIGCONT)
    s = json.loads((out / "summary.json").read_text())
    assert s.get("time_to_certify") is not None and s["invariant_violations"] == 0, (s.get("status"), err[-2000:])
    assert "uav3" in s["lost_uavs"] and "certified at" in s["reason"]     # stopped there: the lost are not waited for


def _alive_pid(pid):
    try:
        os.kill(pid, 0)
        return True
    except ProcessLookupError:
        return False
