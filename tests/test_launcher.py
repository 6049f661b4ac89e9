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
    for kind in ("estimate", "plan"):      # the benchmark's relay figures are measured
        lat = summary["relay_latency_ms"][kind]
        assert 0 < lat["first_hop_median"] <= lat["median"] <= lat["p99"], lat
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


def _start(out, **popen):
    return subprocess.Popen([resolve("uav_search_tools", "start"), "--duration", "600", "--out", str(out)],
                            start_new_session=True, **popen)


def _children_once_up(out, p):
    """PIDs of this launcher's nodes (world and agents), once the world is up."""
    log = out / "world.log"
    deadline = time.monotonic() + 120
    while not (log.exists() and "world: seed" in log.read_text()):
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


def test_interrupt_stops_every_process(tmp_path):
    p = _start(tmp_path / "int", stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    kids = _children_once_up(tmp_path / "int", p)
    os.killpg(p.pid, signal.SIGINT)
    assert p.wait(timeout=60) == 130
    _wait_gone(kids, timeout=1)


def test_a_crashed_node_stops_the_mission(tmp_path):
    p = _start(tmp_path / "crash", stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    kids = _children_once_up(tmp_path / "crash", p)
    victim = next(k for k in kids if "uav_id:=3" in open(f"/proc/{k}/cmdline").read().replace("\0", " "))
    os.kill(victim, signal.SIGKILL)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 1 and "uav3 exited" in err
    _wait_gone(kids, timeout=1)


def test_a_killed_launcher_takes_its_nodes_along(tmp_path):
    p = _start(tmp_path / "orphans", stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    kids = _children_once_up(tmp_path / "orphans", p)
    p.kill()                                   # SIGKILL: the launcher cannot clean up itself
    p.wait()
    _wait_gone(kids)
