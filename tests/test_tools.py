"""The tools: an in-process recording checked by the independent verifier, which
also catches a broken guarantee; the planners compared on the same seeds."""
import json
import subprocess

import shapely

from test_ros_run import resolve


def test_recorded_sets_pass_the_independent_check_and_tampering_fails(tmp_path):
    out = tmp_path / "rec"
    r = subprocess.run([resolve("uav_search_tools", "inprocess"), "--seed", "4", "--duration", "20", "--record-sets",
                        "--out", str(out)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    ok = subprocess.run([resolve("uav_search_tools", "verify"), str(out)], capture_output=True, text=True, timeout=300)
    assert ok.returncode == 0 and "0 violations" in ok.stdout, ok.stdout
    lines = (out / "sets.jsonl").read_text().splitlines()
    assert len(lines) == 40
    # move one listed target's set away from the target: the verifier must say so
    last = json.loads(lines[-1])
    uav, sets = next((u, s) for u, s in last["uavs"].items() if s["targets"])
    j = next(iter(sets["targets"]))
    sets["targets"][j] = shapely.to_wkb(shapely.box(0, 0, 1, 1)).hex()
    lines[-1] = json.dumps(last)
    (out / "sets.jsonl").write_text("\n".join(lines) + "\n")
    bad = subprocess.run([resolve("uav_search_tools", "verify"), str(out)], capture_output=True, text=True, timeout=300)
    assert bad.returncode == 1 and f"target {j}: listed target outside its set" in bad.stdout


def test_montecarlo_compares_every_planner_on_the_same_seeds(tmp_path):
    r = subprocess.run([resolve("uav_search_tools", "montecarlo"), "--runs", "2", "--first-seed", "5", "--duration", "4",
                        "--no-figures", "--out", str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    for planner in ("mpc", "lawnmower", "cover"):
        assert f"| {planner} | 2 | 0 |" in r.stdout, r.stdout
        for seed in (5, 6):
            run = tmp_path / "runs" / planner / f"seed{seed:03d}"
            assert (run / "scenario.yaml").read_text() == (tmp_path / "runs" / "mpc" / f"seed{seed:03d}" /
                                                           "scenario.yaml").read_text()
            assert json.loads((run / "metrics.jsonl").read_text().splitlines()[0])["unexplored_area"] == 90000.0
    assert json.loads((tmp_path / "summary.json").read_text())["seeds"] == [5, 6]


def test_same_seed_same_mission():
    from uav_search_tools.runner import MissionParams, paper_scenario, run
    a, _, _ = run(paper_scenario(9), MissionParams(duration=8.0))
    b, _, _ = run(paper_scenario(9), MissionParams(duration=8.0))
    assert a == b
    c, _, _ = run(paper_scenario(10), MissionParams(duration=8.0))
    assert c != a


def test_watch_marks_a_violated_row_red():
    from uav_search_tools.watch_node import RED, render
    rows = [{"uav": 1, "step": 3, "area_per_cone": [1000.0] * 8, "targets": [1], "neighbours": [2], "violations": 0},
            {"uav": 2, "step": 3, "area_per_cone": [1000.0] * 8, "targets": [], "neighbours": [1], "violations": 2}]
    plain = render(rows).splitlines()
    assert "VIOLATED" not in plain[1] and plain[2].endswith("VIOLATED")
    assert render(rows, colour=True).splitlines()[2].startswith(RED)


def test_progress_line_and_human_summary():
    import io
    from uav_search_tools.progress import MissionProgress, human_summary
    out = io.StringIO()
    p = MissionProgress(10, 0.5, stream=out, enabled=True, min_interval=0.0)
    for k in range(10):
        p.update({"step": k, "unexplored_area": 9000.0 - k, "targets_detected": k, "invariant_violations": 0})
    p.close()
    last = out.getvalue().split("\r")[-1]
    assert "t    5.0/5 s" in last and "area left     8991 m^2" in last and "targets 9" in last
    quiet = io.StringIO()
    MissionProgress(10, 0.5, stream=quiet).update({"step": 0, "unexplored_area": 1.0, "targets_detected": 0,
                                                    "invariant_violations": 0})
    assert quiet.getvalue() == ""                       # not a terminal: silent
    text = human_summary({"status": "completed", "failed": True, "steps": 10, "simulated_time": 5.0,
                          "targets_detected": 3, "targets": 10, "time_all_detected": None,
                          "unexplored_area_end": 812.4, "invariant_violations": 2, "real_time_factor": 12.3},
                         "results/x")
    assert "mission completed (FAILED)" in text and "invariant violations: 2" in text and "812 m^2" in text


def _tool_executables():
    import os
    from ament_index_python.packages import get_package_prefix
    lib = os.path.join(get_package_prefix("uav_search_tools"), "lib", "uav_search_tools")
    return lib, sorted(os.listdir(lib))


def test_every_tool_prints_its_help_and_exits_0_without_starting(tmp_path):
    """watch and record are ROS nodes: --help must not start the monitor (clear-screen
    codes) or a recording (./mission_bag); the others are argparse commands."""
    lib, tools = _tool_executables()
    assert {"watch", "record", "keys", "verify", "plot", "benchmark", "montecarlo", "inprocess", "start",
            "parameters-doc", "netns"} <= set(tools)
    for tool in tools:
        r = subprocess.run([f"{lib}/{tool}", "--help"], capture_output=True, text=True, timeout=60, cwd=tmp_path)
        assert r.returncode == 0 and r.stdout.startswith("usage:") and "\x1b[" not in r.stdout, (tool, r.stdout[:300])
    assert list(tmp_path.iterdir()) == []
    r = subprocess.run([resolve("uav_search_tools", "record"), "--help"], capture_output=True, text=True, timeout=60)
    assert "--ros-args -p name:=value" in r.stdout and "steps (default 0)" in r.stdout


def test_uavs_help_lists_the_commands():
    import os
    uavs = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "uavs")
    r = subprocess.run([uavs, "--help"], capture_output=True, text=True, timeout=30)
    assert r.returncode == 0 and "bootstrap: colcon" not in r.stdout + r.stderr
    for command in ("mission", "test", "shell", "watch", "record", "verify", "--help"):
        assert f"{command}" in r.stdout, r.stdout


def test_watch_without_a_world_names_the_domain(tmp_path):
    """On a domain where no world runs, watch says so within a few seconds, naming ROS_DOMAIN_ID."""
    import os
    import time
    from uav_search_tools.watch_node import NO_WORLD_HINT_S, no_world_hint
    assert no_world_hint(NO_WORLD_HINT_S - 0.1, "7") is None and "ROS_DOMAIN_ID=7" in no_world_hint(9.0, "7")
    proc = subprocess.Popen([resolve("uav_search_tools", "watch"), "--ros-args", "-p", "clear:=false",
                             "-p", "check_invariant:=false", "-p", "rate:=5.0"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    deadline, line = time.monotonic() + 60, ""
    try:
        while "no world heard" not in line:
            assert time.monotonic() < deadline and proc.poll() is None, line
            line = proc.stdout.readline()
    finally:
        proc.terminate()
        proc.communicate(timeout=30)
    assert f"ROS_DOMAIN_ID={os.environ['ROS_DOMAIN_ID']}" in line and proc.returncode == 0


def test_a_recording_holds_every_topic_and_offers_the_latched_ones_latched(tmp_path):
    """start --record: /world/mission (to the world's FINISHED) and /uav*/estimate_summary are
    recorded; metadata.yaml offers /world/mission and /world/metrics transient local (a replay
    latches them again)."""
    from rclpy.serialization import deserialize_message
    from rosbags.interfaces import QosDurability
    from rosbags.rosbag2 import Reader
    from uav_search_msgs.msg import MissionState
    from uav_search_tools import recording
    out = tmp_path / "out"
    r = subprocess.run([resolve("uav_search_tools", "start"), "--duration", "2", "--uavs", "2", "--record",
                        "--out", str(out)], capture_output=True, text=True, timeout=240)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    with Reader(out / "recording") as reader:
        conns = {c.topic: c for c in reader.connections}
    assert {"/world/mission", "/world/metrics", "/uav1/estimate_summary", "/uav2/estimate_summary"} <= set(conns)
    assert conns["/world/mission"].msgcount >= 1 and conns["/world/metrics"].msgcount == 4   # + a beat per 1 s step
    for topic, c in conns.items():
        (qos,) = c.ext.offered_qos_profiles
        latched = topic in ("/world/mission", "/world/metrics")
        assert qos.durability == (QosDurability.TRANSIENT_LOCAL if latched else QosDurability.VOLATILE), topic
    assert conns["/world/metrics"].ext.offered_qos_profiles[0].depth == 4
    last = list(recording.read_messages(out / "recording", {"/world/mission"}))[-1][3]
    assert deserialize_message(last, MissionState).state == MissionState.FINISHED      # the world's end is in it


def test_a_recording_of_a_mission_that_stops_when_certified_ends_with_it(tmp_path):
    """start --record --stop-when-certified: the recorder closes once it holds the world's
    FINISHED (verified with the mission's keystore) and every step flown, well before the
    mission's nominal length, and the launcher exits 0 (it waited for the recorder)."""
    from rclpy.serialization import deserialize_message
    from uav_search_msgs.msg import MissionState
    from uav_search_tools import recording
    from uav_search_world.scenario import ScenarioParams, generate
    small = generate(5, ScenarioParams(region=(0.0, 0.0, 150.0, 150.0), uav_start_region=(0.0, 0.0, 150.0, 150.0),
                                       obstacle_count=2, target_count=3, uav_count=4))
    small.save(str(tmp_path / "small.yaml"))
    out = tmp_path / "out"
    r = subprocess.run([resolve("uav_search_tools", "start"), "--planner", "cover", "--scenario-file",
                        str(tmp_path / "small.yaml"), "--stop-when-certified", "--duration", "600", "--record",
                        "--no-figures", "--out", str(out)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["time_to_certify"] is not None and summary["steps"] < 1200
    bag = out / "recording"
    last = deserialize_message(list(recording.read_messages(bag, {"/world/mission"}))[-1][3], MissionState)
    assert last.state == MissionState.FINISHED and last.step == summary["steps"]
    assert recording.topic_counts(bag)["/world/metrics"] == summary["steps"]
    assert "recording complete (completed after" in (out / "recorder.log").read_text()
