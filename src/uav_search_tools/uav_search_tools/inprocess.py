"""``inprocess``: one mission in one process (no ROS graph), same model and results as ``start``."""
import argparse
import json
import os
import sys

from uav_search_world.scenario import Scenario, ScenarioParams, generate

from .runner import MissionParams, run


def main(argv=None):
    ap = argparse.ArgumentParser(prog="inprocess", description=__doc__)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--uavs", type=int, default=4)
    ap.add_argument("--duration", type=float, default=600.0)
    ap.add_argument("--planner", choices=("mpc", "lawnmower", "cover"), default="mpc")
    ap.add_argument("--stop-when-certified", action="store_true",
                    help="end the mission once every UAV's phi(Xbar_i) <= 0.1%% of the region")
    ap.add_argument("--scenario-file", default="")
    ap.add_argument("--out", default=None, help="output directory (default results/inprocess-seed<seed>)")
    ap.add_argument("--record-sets", action="store_true", help="also write every UAV's sets per step (sets.jsonl)")
    ap.add_argument("--sets-steps", type=int, nargs="+", default=None, metavar="K",
                    help="write the sets at these steps only (implies --record-sets)")
    args = ap.parse_args(sys.argv[1:] if argv is None else argv)
    scenario = (Scenario.load(args.scenario_file) if args.scenario_file
                else generate(args.seed, ScenarioParams(uav_count=args.uavs)))
    out = args.out or os.path.join("results", f"inprocess-seed{args.seed}")
    record = args.record_sets or args.sets_steps is not None
    _, summary, _ = run(scenario, MissionParams(duration=args.duration, planner=args.planner,
                                                      stop_when_certified=args.stop_when_certified), out, record,
                        sets_steps=set(args.sets_steps) if args.sets_steps else None)
    print(json.dumps(summary, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
