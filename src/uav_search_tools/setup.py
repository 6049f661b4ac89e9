from glob import glob

from setuptools import find_packages, setup

package_name = "uav_search_tools"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
        ("share/" + package_name + "/config/presets", glob("config/presets/*.yaml")),
        ("share/" + package_name + "/launch", glob("launch/*.launch.py")),
        ("share/" + package_name + "/rviz", glob("rviz/*.rviz")),
    ],
    install_requires=["setuptools"],
    tests_require=["pytest"],
    zip_safe=True,
    maintainer="uav-search maintainers",
    maintainer_email="maintainers@uav-search.org",
    description="Start, watch, record, plot and benchmark uav-search missions.",
    license="Apache-2.0",
    entry_points={"console_scripts": [
        "start = uav_search_tools.start:main",
        "netns = uav_search_tools.netns:main",
        "inprocess = uav_search_tools.inprocess:main",
        "benchmark = uav_search_tools.benchmark:main",
        "verify = uav_search_tools.verify:main",
        "plot = uav_search_tools.plot:main",
        "montecarlo = uav_search_tools.montecarlo:main",
        "campaign = uav_search_tools.campaign:main",
        "record = uav_search_tools.recorder_node:main",
        "watch = uav_search_tools.watch_node:main",
        "parameters-doc = uav_search_tools.parameters_doc:main",
        "keys = uav_search_tools.keys:main",
        "area = uav_search_tools.area:main",
        "flood = uav_search_tools.flood:main",
        "attack = uav_search_tools.attack:main",
    ]},
)
