"""The `ros2 run` contract: each executable is lib/<package>/<executable>
under the package's prefix in the ament index, and the nodes come up on the
graph with `--ros-args -p uav_id:=2 -r __ns:=/uav2`."""
import os
import subprocess

import pytest

from helpers import spin_until

NODES = [("uav_search_agent", "agent", "agent"), ("uav_search_world", "world", "world"),
         ("uav_search_tools", "record", "recorder"), ("uav_search_tools", "watch", "watch")]
CLIS = [("uav_search_tools", "start"), ("uav_search_tools", "inprocess"), ("uav_search_tools", "benchmark"),
        ("uav_search_tools", "verify"), ("uav_search_tools", "compare"), ("uav_search_tools", "plot"),
        ("uav_search_tools", "montecarlo")]


def resolve(package, executable):
    """What ros2run does: <prefix of package>/lib/<package>/<executable>."""
    from ament_index_python.packages import get_package_prefix
    path = os.path.join(get_package_prefix(package), "lib", package, executable)
    assert os.path.isfile(path) and os.access(path, os.X_OK), path
    return path


@pytest.mark.parametrize("package, executable, node_name", NODES)
def test_node_executables_come_up_on_the_graph(ros_context, tmp_path, package, executable, node_name):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    exe = resolve(package, executable)
    proc = subprocess.Popen([exe, "--ros-args", "-p", "uav_id:=2", "-r", "__ns:=/uav2"], cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True)
    probe = rclpy.create_node("probe", context=ros_context)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(probe)
    try:
        spin_until(ex, lambda: (node_name, "/uav2") in probe.get_node_names_and_namespaces(), timeout=30)
        assert proc.poll() is None
    finally:
        proc.terminate()
        out = proc.communicate(timeout=10)[0].decode()
        ex.shutdown()
        probe.destroy_node()
    assert "Traceback" not in out, out


@pytest.mark.parametrize("package, executable", CLIS)
def test_tool_executables_resolve_and_run(package, executable):
    exe = resolve(package, executable)
    r = subprocess.run([exe, "--help"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "usage" in r.stdout.lower()


def test_bad_parameter_is_refused_at_start_with_a_clear_message():
    exe = resolve("uav_search_agent", "agent")
    r = subprocess.run([exe, "--ros-args", "-p", "uav_id:=3", "-p", "mpc.alpha1:=.nan"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "mpc.alpha1" in r.stderr
    r = subprocess.run([resolve("uav_search_world", "world"), "--ros-args", "-p", "mode:=sometimes"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "mode" in r.stderr
    for exe, param, name in (("record", "storage:=floppy", "storage"), ("watch", "rate:=-1.0", "rate")):
        r = subprocess.run([resolve("uav_search_tools", exe), "--ros-args", "-p", param],
                           capture_output=True, text=True, timeout=60)
        assert r.returncode == 2 and name in r.stderr, r.stderr
