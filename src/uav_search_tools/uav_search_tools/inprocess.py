"""``inprocess``: one mission in one process (no ROS graph), same model and results as ``start``.

Shows the mission's progress on a terminal, prints a short summary at the end
(the whole JSON is in summary.json) and writes the Fig. 4 map (at the last
step whose sets were recorded; the last step by default) and Fig. 5 curves
into the results directory. Exit code 0 if the guarantee held, 1 if not,
130 on Ctrl-C (everything up to the last step written)."""
import argparse
import json
import os
import sys

from uav_search_world.scenario import Scenario

from .insider import add_liar_argument, insider_mission
from .presets import add_preset_argument, load_preset
from .progress import MissionProgress, human_summary
from .runner import (add_byzantine_argument, add_fault_arguments, preset_mission, preset_scenario, run,
                     with_byzantine_tolerance)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="inprocess", description=__doc__)
    ap.add_argument("--seed", type=int, default=1)
    add_preset_argument(ap)
    ap.add_argument("--uavs", type=int, default=None, help="number of UAVs (default: the preset's)")
    ap.add_argument("--duration", type=float, default=600.0)
    ap.add_argument("--planner", choices=("mpc", "lawnmower", "cover"), default="mpc")
    ap.add_argument("--stop-when-certified", action="store_true",
                    help="end the mission once every UAV's phi(Xbar_i) <= 0.1%% of the region")
    add_fault_arguments(ap)
    add_byzantine_argument(ap)
    add_liar_argument(ap)
    ap.add_argument("--scenario-file", default="")
    ap.add_argument("--out", default=None, help="output directory (default results/inprocess-seed<seed>)")
    ap.add_argument("--record-sets", action="store_true", help="also write every UAV's sets per step (sets.jsonl)")
    ap.add_argument("--sets-steps", type=int, nargs="+", default=None, metavar="K",
                    help="write the sets at these steps only (implies --record-sets)")
    ap.add_argument("--no-figures", action="store_true", help="do not write map.png and curves.png")
    args = ap.parse_args(sys.argv[1:] if argv is None else argv)
    preset = load_preset(args.preset)
    scenario = (Scenario.load(args.scenario_file) if args.scenario_file
                else preset_scenario(preset, args.seed, args.uavs))
    out = args.out or os.path.join("results", f"inprocess-seed{args.seed}")
    params = preset_mission(preset, duration=args.duration, planner=args.planner,
                            stop_when_certified=args.stop_when_certified, lose=tuple(args.lose),
                            join=tuple(args.join))
    try:
        params = with_byzantine_tolerance(params, args.byzantine_tolerance)
        params.agent.validate()
    except ValueError as e:
        ap.error(str(e))
    ids = [i for i, _ in scenario.uavs]
    unknown = sorted({i for i, _ in args.lose + args.join} - set(ids))
    if unknown:
        ap.error(f"--lose/--join: UAV(s) {unknown} not in the fleet {ids}")
    try:
        mission = insider_mission(scenario, params, args.liar)
    except ValueError as exc:
        ap.error(str(exc))
    steps = int(round(args.duration / params.agent.dynamics.period))
    sets_steps = set(args.sets_steps) if args.sets_steps else (None if args.record_sets else {steps - 1})
    progress = MissionProgress(steps, params.agent.dynamics.period)
    try:
        _, summary, _ = run(scenario, params, out, True, sets_steps=sets_steps, progress=lambda r, n: progress.update(r),
                            mission=mission)
    except KeyboardInterrupt:
        progress.close()
        with open(os.path.join(out, "summary.json")) as f:
            print(human_summary(json.load(f), out))
        return 130
    progress.close()
    if not args.no_figures and summary["steps"]:
        from .plot import mission_figures
        summary["figures"] = [os.path.basename(p) for p in mission_figures(out)]
        with open(os.path.join(out, "summary.json"), "w") as f:
            json.dump(summary, f, indent=2)
    print(human_summary(summary, out))
    return 1 if summary["failed"] else 0


if __name__ == "__main__":
    sys.exit(main())
