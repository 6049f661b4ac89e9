"""The `ros2 run` contract: each executable is lib/<package>/<executable>
under the package's prefix in the ament index, and the nodes come up on the
graph with `--ros-args -p uav_id:=2 -r __ns:=/uav2`."""
import os
import signal
import subprocess
import time

import pytest

from helpers import spin_until

NODES = [("uav_search_agent", "agent", "agent"), ("uav_search_world", "world", "world"),
         ("uav_search_tools", "record", "recorder"), ("uav_search_tools", "watch", "watch")]
CLIS = [("uav_search_tools", "start"), ("uav_search_tools", "netns"), ("uav_search_tools", "inprocess"),
        ("uav_search_tools", "benchmark"), ("uav_search_tools", "verify"),
        ("uav_search_tools", "plot"), ("uav_search_tools", "montecarlo")]


def resolve(package, executable):
    """What ros2run does: <prefix of package>/lib/<package>/<executable>."""
    from ament_index_python.packages import get_package_prefix
    path = os.path.join(get_package_prefix(package), "lib", package, executable)
    assert os.path.isfile(path) and os.access(path, os.X_OK), path
    return path


@pytest.mark.parametrize("package, executable, node_name", NODES)
def test_node_executables_come_up_on_the_graph(ros_context, tmp_path, keystore, package, executable, node_name):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    exe = resolve(package, executable)
    proc = subprocess.Popen([exe, "--ros-args", "-p", "uav_id:=2", "-p", f"keystore:={keystore}", "-r", "__ns:=/uav2"],
                            cwd=tmp_path,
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


def test_bad_parameter_is_refused_at_start_with_a_clear_message(keystore):
    exe = resolve("uav_search_agent", "agent")
    r = subprocess.run([exe, "--ros-args", "-p", "uav_id:=3", "-p", "mpc.alpha1:=.nan", "-p", f"keystore:={keystore}"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "mpc.alpha1" in r.stderr
    r = subprocess.run([resolve("uav_search_world", "world"), "--ros-args", "-p", "mode:=sometimes",
                        "-p", f"keystore:={keystore}"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "mode" in r.stderr
    r = subprocess.run([exe, "--ros-args", "-p", "uav_id:=3"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "keystore is not set" in r.stderr and r.stderr.count("\n") == 1, r.stderr
    for exe, param, name in (("record", "storage:=floppy", "storage"), ("watch", "rate:=-1.0", "rate")):
        r = subprocess.run([resolve("uav_search_tools", exe), "--ros-args", "-p", param],
                           capture_output=True, text=True, timeout=60)
        assert r.returncode == 2 and name in r.stderr, r.stderr


def _mission_yaml():
    from ament_index_python.packages import get_package_share_directory
    return os.path.join(get_package_share_directory("uav_search_tools"), "config", "mission.yaml")


def test_command_line_overrides_win_over_the_parameter_file(tmp_path, keystore):
    """`ros2 run ... --params-file mission.yaml -p uav_id:=2`: the -p value is the one used."""
    exe = resolve("uav_search_agent", "agent")
    proc = subprocess.Popen([exe, "--ros-args", "--params-file", _mission_yaml(), "-p", "uav_id:=3",
                             "-p", f"keystore:={keystore}",
                             "-p", "planner:=lawnmower", "-r", "__ns:=/uav3"], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)
    line = proc.stdout.readline()
    while line and "ready" not in line:
        line = proc.stdout.readline()
    proc.terminate()
    rest = proc.communicate(timeout=10)[0]
    assert "UAV 3 ready (lawnmower" in line, line + rest
    assert proc.returncode == 0


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signals_once_or_twice_end_the_nodes_quietly_and_the_world_keeps_its_results(tmp_path, keystore, sig):
    """World + 2 agents started by hand: a signal (twice) to each ends it with
    code 0 and no traceback; the world writes summary.json marked interrupted
    with every step it had measured."""
    import json
    out = tmp_path / "out"
    common = ["--ros-args", "--params-file", _mission_yaml(), "-p", "fleet:=[1, 2]", "-p", f"keystore:={keystore}"]
    world = [resolve("uav_search_world", "world"), *common, "-p", "scenario.uav_count:=2",
             "-p", f"output_dir:={out}"]
    agents = [[resolve("uav_search_agent", "agent"), *common, "-p", f"uav_id:={i}", "-r", f"__ns:=/uav{i}"]
              for i in (1, 2)]
    # a background job of a non-interactive shell ignores SIGINT: give the children the default
    procs = [subprocess.Popen(a, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True,
                              preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
             for a in [world, *agents]]
    try:
        metrics = out / "metrics.jsonl"
        deadline = time.monotonic() + 60
        while not (metrics.exists() and len(metrics.read_text().splitlines()) >= 4):
            assert time.monotonic() < deadline and all(p.poll() is None for p in procs)
            time.sleep(0.1)
        for p in procs:
            p.send_signal(sig)
            p.send_signal(sig)
        outputs = [p.communicate(timeout=30)[0] for p in procs]
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
    for p, text in zip(procs, outputs):
        assert p.returncode == 0 and "Traceback" not in text, text
    summary = json.loads((out / "summary.json").read_text())
    records = [json.loads(line) for line in metrics.read_text().splitlines()]
    assert summary["status"] == "interrupted" and summary["steps"] == len(records) >= 4
