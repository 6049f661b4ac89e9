"""Test set-up: every test session gets a ROS_DOMAIN_ID of its own (held by a
lock file) and keeps DDS discovery on this machine, so parallel runs never see
each other. ROS-free tests do not need any of it. Hypothesis draws the same
examples in every run (derandomize): a property test passes or fails for good."""
import os
import sys

import pytest
from hypothesis import settings

sys.path.insert(0, os.path.dirname(__file__))

from uav_search_tools.processes import DomainLock  # noqa: E402

_lock = DomainLock()
os.environ["ROS_DOMAIN_ID"] = str(_lock.domain)
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
settings.register_profile("uavs", derandomize=True)
settings.load_profile("uavs")


@pytest.fixture
def ros_context():
    """An initialised rclpy context, shut down after the test."""
    import rclpy
    from rclpy.context import Context
    ctx = Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.try_shutdown(context=ctx)


@pytest.fixture(scope="session")
def keystore(tmp_path_factory):
    """A mission keystore for the world (0) and UAVs 1-8, as `./uavs keys create` makes it."""
    from uav_search_agent.protocol.signing import create_keystore
    path = tmp_path_factory.mktemp("keys") / "keys"
    create_keystore(str(path), list(range(1, 9)))
    return str(path)
