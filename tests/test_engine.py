"""The Monte Carlo engine on Dask distributed (engine.py): a worker killed mid-run loses only
that run, retried on another worker; results identical to a serial run; the campaign's cells."""
import json
import os
import signal
import subprocess
import time

import pytest

from test_ros_run import resolve

TIMING = {"compute_time", "real_time_factor"}      # wall-clock figures of a summary; the rest is the mission's


def _executing(dask_worker):
    return os.getpid(), [ts.key for ts in dask_worker.state.executing]


def _task_state(key, dask_scheduler):
    ts = dask_scheduler.tasks.get(key)
    return (ts.state, ts.processing_on.address if ts.processing_on else None) if ts else (None, None)


def _kill_a_worker_mid_run(client, deadline):
    """SIGKILL a worker while it runs a mission (stopped first, so that the mission cannot
    end in between); returns (pid, key of that mission)."""
    while time.monotonic() < deadline:
        for address, (pid, keys) in client.run(_executing).items():
            if not keys:
                continue
            os.kill(pid, signal.SIGSTOP)
            if client.run_on_scheduler(_task_state, keys[0]) == ("processing", address):
                os.kill(pid, signal.SIGKILL)
                return pid, keys[0]
            os.kill(pid, signal.SIGCONT)
        time.sleep(0.01)                          # polling the condition, bounded by the deadline
    pytest.fail("no worker ran a mission before the deadline")


def _mission_files(directory):
    files = {p: (directory / p).read_bytes() for p in ("metrics.jsonl", "scenario.yaml")}
    summary = json.loads((directory / "summary.json").read_text())
    return files, {k: v for k, v in summary.items() if k not in TIMING}


def test_a_worker_killed_mid_run_loses_only_that_run_and_results_match_a_serial_run(tmp_path):
    import threading
    from uav_search_tools import engine, montecarlo
    specs = [montecarlo.spec(p, s, 5.0) for p in ("mpc", "lawnmower") for s in (1, 2)]
    out, done = tmp_path / "dask", []
    with engine.cluster(workers=2) as client:
        outcome = {}
        runner = threading.Thread(target=lambda: outcome.update(
            zip(("results", "failures"), engine.run_all(client, str(out), specs, done.append))))
        runner.start()
        killed_pid, killed_key = _kill_a_worker_mid_run(client, time.monotonic() + 120)
        runner.join(timeout=300)
        assert not runner.is_alive()
    assert outcome["failures"] == []
    assert sorted((r.spec.variant, r.spec.seed) for r in done) == sorted((s.variant, s.seed) for s in specs)
    lost = [r for r in done if killed_key.startswith(f"mission-{r.spec.variant}-seed{r.spec.seed:03d}-")]
    assert len(lost) == 1 and not lost[0].worker.endswith(f":{killed_pid}"), "the killed run was not rerun elsewhere"
    serial = tmp_path / "serial"
    for s in specs:                                # the same seeds, one after another in this process
        engine.publish(str(serial), engine.run_mission(s))
    runs = sorted(p.relative_to(out) for p in out.glob("runs/*/seed*"))
    assert len(runs) == len(specs) and not list(out.glob("runs/*/.*"))
    for run in runs:
        assert _mission_files(out / run) == _mission_files(serial / run), run
    assert engine.pending(str(out), specs) == []   # a finished run is never redone


def test_campaign_shares_missions_by_weight_and_covers_every_axis():
    from uav_search_tools import campaign
    cells = campaign.cells()
    assert len(cells) == 3 * (3 * 3 + 2 * 3)       # presets x (planners x relays + certifying x relays, UAV lost)
    counts = campaign.allocate(1000, cells)
    assert sum(counts) == 1000 and min(counts) >= 1
    by = {c.name: n for c, n in zip(cells, counts)}
    assert by["paper+mpc+clean"] > by["8uav-600m+mpc+clean"] > by["16uav-1km+mpc+clean"]
    specs = campaign.specs(30, ("paper",))
    assert len(specs) == 30 and all(s.params.stop_when_certified for s in specs)
    lossy = [s for s in specs if s.variant == "paper+cover+faulty30+lose2@60"]
    assert [s.params.link.seed for s in lossy] == [1, 2] and lossy[0].params.link.loss == 0.3
    assert lossy[0].params.lose == ((2, 60.0),)
    assert not any(s.params.lose for s in specs if s.params.planner == "mpc")


def test_campaign_command_prints_the_result_table(tmp_path):
    r = subprocess.run([resolve("uav_search_tools", "campaign"), "--missions", "3", "--presets", "paper",
                        "--duration", "3", "--workers", "1", "--out", str(tmp_path)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "| all | 3 | 0 | 0 / 3 (0%) |" in r.stdout, r.stdout
    assert "this session: 3 missions in wall" in r.stdout
    assert len(list(tmp_path.glob("runs/*/seed001/cost.json"))) == 3 and (tmp_path / "summary.md").exists()
