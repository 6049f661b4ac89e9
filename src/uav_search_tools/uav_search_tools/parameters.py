"""Parameters of the tools' nodes (recorder, watch), ROS-free: defaults in the
dataclasses, meanings and ranges in DOCS (ros.params makes the descriptors,
validate() checks the same ranges)."""
from dataclasses import dataclass

from uav_search_agent.params_io import Doc, check_ranges


def _check_fleet(fleet):
    if not fleet:
        raise ValueError("fleet must list at least one UAV id")


@dataclass(frozen=True)
class RecorderParams:
    output: str = "mission_bag"
    storage: str = "mcap"
    fleet: tuple = (1, 2, 3, 4)
    steps: int = 0
    publish_truth: bool = True
    keystore: str = ""

    def validate(self):
        check_ranges(self, RECORDER_DOCS)
        _check_fleet(self.fleet)
        return self


@dataclass(frozen=True)
class WatchParams:
    fleet: tuple = (1, 2, 3, 4)
    rate: float = 2.0
    check_invariant: bool = True
    clear: bool = True

    def validate(self):
        check_ranges(self, WATCH_DOCS)
        _check_fleet(self.fleet)
        return self


FLEET = Doc("the UAV ids whose topics to use", "", 1, 10000)
RECORDER_DOCS = {
    "output": Doc("the rosbag2 directory to create (it must not exist)", ""),
    "storage": Doc("mcap or sqlite3", ""),
    "fleet": FLEET,
    "steps": Doc("the mission's steps: the recorder closes the recording and exits once it holds the world's end "
                 "and every step flown (fewer when the mission ended sooner; 0: record until stopped)", "",
                 0, 10**9),
    "keystore": Doc("the mission's keystore: the world's MissionState FINISHED, verified with it, tells the "
                    "recorder the mission ended (a mission that stops when certified, or lost UAVs); '': only "
                    "the world's leaving does", ""),
    "publish_truth": Doc("whether the world publishes /world/ground_truth (counted when complete)", ""),
}
WATCH_DOCS = {
    "fleet": FLEET,
    "rate": Doc("refreshes per second (wall time)", "1/s", 0.01, 100.0),
    "check_invariant": Doc("decode the latest estimates and check them on the ground truth at each refresh", ""),
    "clear": Doc("redraw in place (ANSI); false appends one table per refresh", ""),
}
