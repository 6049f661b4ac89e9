from setuptools import find_packages, setup

package_name = "uav_search_agent"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="uav-search maintainers",
    maintainer_email="maintainers@uav-search.org",
    description="One UAV of uav-search: set-membership estimator, SM-MPC and the node wrapping them.",
    license="Apache-2.0",
    entry_points={"console_scripts": [
        "agent = uav_search_agent.ros.agent_node:main",
    ]},
)
