from setuptools import find_packages, setup

package_name = "uav_search_world"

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
    description="The uav-search world simulation and range-gated relay node.",
    license="Apache-2.0",
    entry_points={"console_scripts": [
        "world = uav_search_world.world_node:main",
    ]},
)
