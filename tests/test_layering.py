"""ROS at the edges: outside a ros/ folder and the *_node.py files, no module of
src/ imports rclpy, a message package or a ROS adapter (imports inside
functions count too)."""
import ast
import functools
import pathlib

import pytest

SRC = pathlib.Path(__file__).resolve().parent.parent / "src"
ROS_PACKAGES = {"rclpy", "rosgraph_msgs", "visualization_msgs", "builtin_interfaces", "std_msgs", "uav_search_msgs"}

# Known offenders, to be moved into a ros/ room (or off the adapters); the list
# only shrinks, and an entry that no longer offends fails test_allow_list_is_current.
ALLOWED = {
    "uav_search_tools/uav_search_tools/recording.py",          # recording reader: the agent's ros.codec
}


def is_edge(relative):
    """A module that may speak ROS: in a ros/ folder, or a node."""
    return "ros" in relative.parts[:-1] or relative.name.endswith("_node.py")


def module_name(relative):
    """uav_search_agent/uav_search_agent/model/tiles.py -> uav_search_agent.model.tiles."""
    parts = list(relative.with_suffix("").parts[1:])
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def is_ros(module):
    """rclpy, a message package, or one of the project's adapters (a ros/ module, ros_*, *_node)."""
    parts = module.split(".")
    if parts[0] in ROS_PACKAGES:
        return True
    return parts[0].startswith("uav_search_") and ("ros" in parts[1:] or
                                                    any(p.startswith("ros_") or p.endswith("_node") for p in parts[1:]))


def imported(source, module, is_package=False):
    """Every absolute module name ``source`` (the text of ``module``) imports, at
    any depth, with relative imports resolved; ``from a import b`` gives a and a.b."""
    package = module.split(".") if is_package else module.split(".")[:-1]
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = package[:len(package) - node.level + 1] if node.level else []
            name = ".".join(base + ([node.module] if node.module else []))
            yield name
            yield from (f"{name}.{alias.name}" for alias in node.names)


def ros_imports(source, module, is_package=False):
    return sorted({m for m in imported(source, module, is_package) if is_ros(m)})


@functools.cache
def offenders():
    found = {}
    for path in sorted(SRC.glob("*/**/*.py")):
        relative = path.relative_to(SRC)
        if "build" in relative.parts or is_edge(relative):
            continue
        bad = ros_imports(path.read_text(), module_name(relative), relative.name == "__init__.py")
        if bad:
            found[relative.as_posix()] = bad
    return found


def test_the_check_catches_ros_imports_anywhere():
    snippet = ("import numpy\n"
               "from std_msgs.msg import Header\n"
               "def f():\n"
               "    import rclpy.serialization\n"
               "    from .ros import codec\n"
               "    from ..ros_messages import x\n"
               "    from uav_search_msgs import msg as m\n")
    assert ros_imports(snippet, "uav_search_world.sub.mod") == [
        "rclpy.serialization", "std_msgs.msg", "std_msgs.msg.Header", "uav_search_msgs", "uav_search_msgs.msg",
        "uav_search_world.ros_messages", "uav_search_world.ros_messages.x", "uav_search_world.sub.ros",
        "uav_search_world.sub.ros.codec"]
    assert ros_imports("from . import ros\n", "uav_search_agent", is_package=True) == ["uav_search_agent.ros"]
    assert ros_imports("import numpy, shapely\nfrom .model.tiles import Tiling\nimport rosbags.rosbag2\n"
                       "from uav_search_agent.protocol.signing import Signer\n", "uav_search_agent.agent") == []


def test_edges_are_the_ros_rooms_and_the_nodes():
    assert is_edge(pathlib.Path("uav_search_agent/uav_search_agent/ros/codec.py"))
    assert is_edge(pathlib.Path("uav_search_world/uav_search_world/world_node.py"))
    assert not is_edge(pathlib.Path("uav_search_world/uav_search_world/ros_messages.py"))
    assert not is_edge(pathlib.Path("uav_search_agent/uav_search_agent/estimation/estimator.py"))


def test_the_walk_sees_every_package():
    modules = {p.relative_to(SRC).parts[0] for p in SRC.glob("*/**/*.py")}
    assert {"uav_search_agent", "uav_search_world", "uav_search_tools"} <= modules


def test_no_module_outside_the_edges_imports_ros():
    bad = {path: names for path, names in offenders().items() if path not in ALLOWED}
    assert not bad, "modules outside ros/ and the nodes that import ROS:\n" + "\n".join(
        f"  {path}: {', '.join(names)}" for path, names in bad.items())


@pytest.mark.parametrize("path", sorted(ALLOWED))
def test_allow_list_is_current(path):
    assert path in offenders(), f"{path} no longer imports ROS (or moved): remove it from ALLOWED"
