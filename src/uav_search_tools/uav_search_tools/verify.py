"""``verify``: check the guarantee of a recorded mission, independently of the estimator.

Reads scenario.yaml and sets.jsonl (``mission --record-sets``) and, with
shapely alone, checks at every step for every UAV and every true target: the
target is listed and inside its set, or inside Xbar_l for every cone l that
satisfies (10) at it. Exit code 1 and one line per violation if it fails.
"""
import argparse
import json
import os
import sys

import shapely
import yaml


def violations(scenario, sets_lines):
    targets = scenario["targets"]
    for line in sets_lines:
        rec = json.loads(line)
        for uav, sets in rec["uavs"].items():
            unexplored = [shapely.from_wkb(bytes.fromhex(h)) if h else shapely.Polygon() for h in sets["unexplored"]]
            for t in targets:
                pt = shapely.Point(t["x"], t["y"])
                listed = sets["targets"].get(str(t["id"]))
                if listed is not None:
                    if not shapely.from_wkb(bytes.fromhex(listed)).covers(pt):
                        yield rec["step"], uav, t["id"], "listed target outside its set"
                    continue
                bad = [l + 1 for l, ok in enumerate(t["detectable_cones"]) if ok and not unexplored[l].covers(pt)]
                if bad:
                    yield rec["step"], uav, t["id"], f"unlisted target outside Xbar for cones {bad}"


def main(argv=None):
    ap = argparse.ArgumentParser(prog="verify", description=__doc__)
    ap.add_argument("directory", help="a mission output directory with scenario.yaml and sets.jsonl")
    args = ap.parse_args(sys.argv[1:] if argv is None else argv)
    with open(os.path.join(args.directory, "scenario.yaml")) as f:
        scenario = yaml.safe_load(f)
    bad, steps = 0, 0
    with open(os.path.join(args.directory, "sets.jsonl")) as f:
        lines = list(f)
    steps = len(lines)
    for step, uav, target, why in violations(scenario, lines):
        bad += 1
        print(f"step {step}: UAV {uav}, target {target}: {why}")
    print(f"verify: {steps} steps, {len(scenario['targets'])} targets, {bad} violations")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
