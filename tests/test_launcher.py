"""The launcher: world + 4 agent processes on real DDS give the same per-step
metrics as the in-process runner for the same seed, and stop cleanly."""
import json
import os
import signal
import subprocess
import time

import pytest

from test_ros_run import resolve

KEYS = ["step", "unexplored_area", "unexplored_area_per_cone", "target_set_area", "uncertainty",
        "targets_detected", "targets_known_by_all", "invariant_violations"]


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
    for log in out.glob("*.log"):          # no timeouts, no rejections: every message on time
        assert "WARN" not in log.read_text(), log.read_text()


def test_interrupt_stops_every_process(tmp_path):
    out = tmp_path / "int"
    p = subprocess.Popen([resolve("uav_search_tools", "start"), "--duration", "600", "--out", str(out)],
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    _wait_for_world(out, p)
    os.killpg(p.pid, signal.SIGINT)
    assert p.wait(timeout=60) == 130
    _assert_nothing_left()


def _wait_for_world(out, p):
    log = out / "world.log"
    deadline = time.monotonic() + 120
    while not (log.exists() and "world: seed" in log.read_text()):
        assert time.monotonic() < deadline and p.poll() is None
        time.sleep(0.2)


def _assert_nothing_left():
    for exe in ("lib/uav_search_world/world", "lib/uav_search_agent/agent"):
        left = subprocess.run(["pgrep", "-f", exe], capture_output=True, text=True).stdout
        assert left.strip() == "", f"{exe} left running: {left}"


def test_a_crashed_node_stops_the_mission(tmp_path):
    out = tmp_path / "crash"
    p = subprocess.Popen([resolve("uav_search_tools", "start"), "--duration", "600", "--out", str(out)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    _wait_for_world(out, p)
    victim = subprocess.run(["pgrep", "-f", "uav_id:=3"], capture_output=True, text=True).stdout.split()
    assert victim
    os.kill(int(victim[0]), signal.SIGKILL)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 1 and "uav3 exited" in err
    _assert_nothing_left()


def test_a_killed_launcher_takes_its_nodes_along(tmp_path):
    out = tmp_path / "orphans"
    p = subprocess.Popen([resolve("uav_search_tools", "start"), "--duration", "600", "--out", str(out)],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    _wait_for_world(out, p)
    p.kill()                                   # SIGKILL: the launcher cannot clean up itself
    p.wait()
    deadline = time.monotonic() + 30
    while subprocess.run(["pgrep", "-f", "lib/uav_search_agent/agent"], capture_output=True).returncode == 0:
        assert time.monotonic() < deadline, "nodes outlived their launcher"
        time.sleep(0.2)
    _assert_nothing_left()
