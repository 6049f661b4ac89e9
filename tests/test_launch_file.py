"""mission.launch.py with the real launch and launch_ros (a full ROS 2 install,
or the ROS command-line tools built by hand): it starts the world and one agent
per UAV, names the processes world and uav1..uavN, and ends with the mission.
Where `launch` is not importable (the PyPI wheels do not ship it) that test is
skipped. Ctrl-C of a launch is simulated without it: SIGINT to every process,
as launch sends it, and each must end within launch's SIGINT grace."""
import json
import os
import signal
import subprocess
import time

import pytest

from test_ros_run import _mission_yaml, resolve

LAUNCH_SIGINT_GRACE_S = 5.0     # launch's sigterm_timeout: SIGTERM follows SIGINT after it, then SIGKILL
FLEET = list(range(1, 17))      # as preset 16uav-1km


def test_mission_launch_runs_a_short_mission_with_named_processes(tmp_path, capfd):
    launch = pytest.importorskip("launch", reason="`launch` (ros2/launch) is not installed: the ROS 2 wheels on "
                                                   "PyPI do not ship it; a full ROS 2 Jazzy install does")
    pytest.importorskip("launch_ros", reason="`launch_ros` is not installed (not on PyPI)")
    from ament_index_python.packages import get_package_share_directory
    from launch.actions import IncludeLaunchDescription
    from launch.launch_description_sources import PythonLaunchDescriptionSource
    path = os.path.join(get_package_share_directory("uav_search_tools"), "launch", "mission.launch.py")
    out = tmp_path / "out"
    ld = launch.LaunchDescription([IncludeLaunchDescription(
        PythonLaunchDescriptionSource(path),
        launch_arguments={"uavs": "2", "duration": "3.0", "output_dir": str(out)}.items())])
    service = launch.LaunchService()
    service.include_launch_description(ld)
    assert service.run() == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["steps"] == 6 and summary["invariant_violations"] == 0
    text = capfd.readouterr()
    log = text.out + text.err
    for name in ("world", "uav1", "uav2"):
        assert f"[{name}-" in log, log[-2000:]
    assert "uav3" not in log and "agent-" not in log


def test_sigint_as_launch_sends_it_ends_world_and_16_agents_within_the_grace(tmp_path):
    """World + 16 agents mid-mission; SIGINT to each (launch on Ctrl-C; the terminal sends
    it to the group too): every process ends with code 0, no traceback, within
    LAUNCH_SIGINT_GRACE_S; the world's summary.json says "interrupted"."""
    from uav_search_agent.protocol.signing import create_keystore
    out, keystore = tmp_path / "out", str(tmp_path / "keys")
    create_keystore(keystore, FLEET)
    common = ["--ros-args", "--params-file", _mission_yaml(), "-p", f"fleet:={FLEET}", "-p", f"keystore:={keystore}"]
    commands = [[resolve("uav_search_world", "world"), *common, "-p", f"scenario.uav_count:={len(FLEET)}",
                 "-p", f"output_dir:={out}"]]
    commands += [[resolve("uav_search_agent", "agent"), *common, "-p", f"uav_id:={i}", "-r", f"__ns:=/uav{i}"]
                 for i in FLEET]
    procs = [subprocess.Popen(c, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True,
                              preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL)) for c in commands]
    ended = {}
    try:
        metrics, deadline = out / "metrics.jsonl", time.monotonic() + 180
        while not (metrics.exists() and len(metrics.read_text().splitlines()) >= 2):
            assert time.monotonic() < deadline and all(p.poll() is None for p in procs)
            time.sleep(0.1)
        t0 = time.monotonic()
        for p in procs:
            p.send_signal(signal.SIGINT)
        while len(ended) < len(procs) and time.monotonic() < t0 + 4 * LAUNCH_SIGINT_GRACE_S:
            ended.update({k: time.monotonic() - t0 for k, p in enumerate(procs)
                          if k not in ended and p.poll() is not None})
            time.sleep(0.05)
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
        outputs = [p.communicate(timeout=30)[0] for p in procs]
    print("seconds to end after SIGINT (0: the world):", {k: round(t, 2) for k, t in sorted(ended.items())})
    slow = {k: round(ended.get(k, float("inf")), 2) for k in range(len(procs))
            if ended.get(k, float("inf")) > LAUNCH_SIGINT_GRACE_S}
    assert slow == {}, f"processes (0: the world) ending after {LAUNCH_SIGINT_GRACE_S} s: {slow}"
    for p, text in zip(procs, outputs):
        assert p.returncode == 0 and "Traceback" not in text, text[-2000:]
    assert json.loads((out / "summary.json").read_text())["status"] == "interrupted"
