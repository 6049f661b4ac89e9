"""What the figures read: a mission's map, per-step metrics and (some) sets.

Two sources give the same MissionData:
  - a results directory (``start``, ``inprocess``, ``montecarlo`` runs):
    scenario.yaml, metrics.jsonl and, when recorded, sets.jsonl (each UAV's
    sets after fusion at step k);
  - a rosbag2 recording (``start --record``): the world's ground truth and
    metrics, and each UAV's estimate as shared at step k (before fusion).
"""
from dataclasses import dataclass, field
import json
import os

import numpy as np

from uav_search_agent.protocol.wire import decode


@dataclass
class MissionData:
    region: tuple
    obstacles: np.ndarray                     # (k, 5): min_x, min_y, max_x, max_y, height
    targets: list                             # (target_id, x, y)
    records: list                             # per-step metrics (truth.step_metrics)
    sets: dict = field(default_factory=dict)  # step -> uav id -> {"targets": {j: geom}, "unexplored": [geom]}
    source: str = ""
    search_area: str = ""                     # X_T as WKT (estimator.search_area); "" = the region box

    def states(self, uav, until=None):
        """(n, 4) array of [x, y, z, heading] of ``uav`` for steps 0..until."""
        rows = [r["uav_states"][str(uav)] for r in self.records
                if "uav_states" in r and str(uav) in r["uav_states"] and (until is None or r["step"] <= until)]
        return np.array(rows, dtype=float).reshape(-1, 4)

    def uav_ids(self):
        ids = set()
        for r in self.records:
            ids |= {int(i) for i in r.get("uav_states", {})}
        for per_uav in self.sets.values():
            ids |= set(per_uav)
        return sorted(ids)

    def detected_by(self, step):
        """Ids of the targets some UAV had listed by ``step``."""
        out = set()
        for r in self.records:
            if r["step"] <= step:
                out |= set(r.get("detected_target_ids", []))
        return out


def is_recording(path):
    return os.path.isdir(path) and os.path.exists(os.path.join(path, "metadata.yaml"))


def load(path, sets_steps=None):
    """A results directory or a rosbag2 recording (a directory with metadata.yaml).
    ``sets_steps`` (recordings): the steps whose sets to decode (a set or a
    predicate), "last", or None: all."""
    if not os.path.isdir(path):
        raise ValueError(f"{path}: not a results directory or a rosbag2 recording")
    if not is_recording(path):
        return load_results(path)
    from .recording import load_recording          # needs rosbags and the message types
    return MissionData(**load_recording(path, sets_steps))


def load_results(path):
    from uav_search_world.scenario import Scenario
    scenario = Scenario.load(os.path.join(path, "scenario.yaml"))
    records = read_jsonl(os.path.join(path, "metrics.jsonl"))
    sets = {}
    sets_file = os.path.join(path, "sets.jsonl")
    if os.path.exists(sets_file):
        for row in read_jsonl(sets_file):
            sets[int(row["step"])] = {int(i): {
                "targets": {int(j): decode(bytes.fromhex(h)) for j, h in u["targets"].items()},
                "unexplored": [decode(bytes.fromhex(h)) for h in u["unexplored"]]}
                for i, u in row["uavs"].items()}
    return MissionData(region=tuple(scenario.params.region), obstacles=np.asarray(scenario.obstacles, dtype=float),
                       targets=[(t.target_id, t.x, t.y) for t in scenario.targets], records=records, sets=sets,
                       source=path, search_area=scenario.params.search_area)


def read_jsonl(path):
    with open(path) as f:
        return [json.loads(line) for line in f if line.strip()]
