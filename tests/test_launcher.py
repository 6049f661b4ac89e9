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


def test_interrupt_stops_every_process(tmp_path):
    out = tmp_path / "int"
    p = subprocess.Popen([resolve("uav_search_tools", "start"), "--duration", "600", "--out", str(out)],
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    log = out / "world.log"
    deadline = time.monotonic() + 120
    while not (log.exists() and "world: seed" in log.read_text()):     # the world is up
        assert time.monotonic() < deadline and p.poll() is None
        time.sleep(0.2)
    os.killpg(p.pid, signal.SIGINT)
    code = p.wait(timeout=60)
    assert code == 130
    for exe in ("lib/uav_search_world/world", "lib/uav_search_agent/agent"):
        leftover = subprocess.run(["pgrep", "-f", exe], capture_output=True, text=True).stdout
        assert leftover.strip() == "", f"{exe} left running: {leftover}"
