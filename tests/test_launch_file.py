"""mission.launch.py with the real launch and launch_ros (a full ROS 2 install,
or the ROS command-line tools built by hand): it starts the world and one agent
per UAV, names the processes world and uav1..uavN, and ends with the mission.
Where `launch` is not importable (the PyPI wheels do not ship it) it is skipped."""
import json
import os

import pytest

launch = pytest.importorskip("launch", reason="`launch` (ros2/launch) is not installed: the ROS 2 wheels on PyPI "
                                               "do not ship it; a full ROS 2 Jazzy install does")
pytest.importorskip("launch_ros", reason="`launch_ros` is not installed (not on PyPI)")


def test_mission_launch_runs_a_short_mission_with_named_processes(tmp_path, capfd):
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
