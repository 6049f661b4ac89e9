"""``start``: the default search mission, world + one process per UAV on real DDS.

Starts ``lib/uav_search_world/world`` and N ``lib/uav_search_agent/agent``
processes with a ROS_DOMAIN_ID no other run holds, waits for the mission to
end, stops every process (also on Ctrl-C or when a node dies), and leaves the
results in the output directory: metrics.jsonl, summary.json, scenario.yaml
and one log per node. With ``--record``, a recorder node writes every topic
to a rosbag2 recording; the world and the agents wait for it before step 0,
and the launcher waits for it to hold the last step before stopping.
"""
import argparse
import json
import os
import signal
import sys
import time

from ament_index_python.packages import get_package_share_directory

from uav_search_world.scenario import Scenario

from .processes import DomainLock, ProcessGroup, executable


def parse_args(argv):
    ap = argparse.ArgumentParser(prog="start", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--uavs", type=int, default=4, help="number of UAVs (paper: 4)")
    ap.add_argument("--duration", type=float, default=600.0, help="simulated seconds (paper: 600)")
    ap.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep")
    ap.add_argument("--planner", choices=("mpc", "lawnmower", "cover"), default="mpc")
    ap.add_argument("--scenario-file", default="", help="scenario YAML instead of --seed")
    ap.add_argument("--out", default=None, help="output directory (default results/mission-seed<seed>)")
    ap.add_argument("--world-params", default=None, help="world node parameter YAML")
    ap.add_argument("--agent-params", default=None, help="agent node parameter YAML")
    ap.add_argument("--domain-id", type=int, default=None)
    ap.add_argument("--record", nargs="?", const="", default=None, metavar="PATH",
                    help="record every topic to a rosbag2 recording (default <out>/recording)")
    ap.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap", help="recording format")
    args = ap.parse_args(argv)
    if args.uavs < 1 or args.uavs > 64:
        ap.error("--uavs must be in [1, 64]")
    if not args.duration > 0:
        ap.error("--duration must be > 0")
    return args


def _wait_for_the_end(group, out):
    """Exit code of the mission: the world's, once the recorder (if any) holds everything."""
    name, rc = group.first_exit()
    if name == "recorder" and rc == 0:          # it holds every step already
        name, rc = group.first_exit(ignore=("recorder",))
    if name != "world":
        print(f"start: {name} exited with code {rc} before the mission ended; stopping "
              f"(see {os.path.join(out, name + '.log')})", file=sys.stderr)
        return 1
    if rc != 0:
        print(f"start: the world exited with code {rc} (see {os.path.join(out, 'world.log')})", file=sys.stderr)
        return rc
    if "recorder" in group.procs:
        rc = group.wait("recorder", timeout=120.0)
        if rc != 0:
            print(f"start: the recorder did not complete ({'timed out' if rc is None else f'code {rc}'}; see "
                  f"{os.path.join(out, 'recorder.log')})", file=sys.stderr)
            return 1
    return 0


def _period(world_yaml):
    """T of the world's parameter file (the recorder counts steps)."""
    import yaml
    with open(world_yaml) as f:
        return float(yaml.safe_load(f)["world"]["ros__parameters"]["dynamics"]["period"])


def _terminate(signum, frame):
    raise KeyboardInterrupt


def main(argv=None):
    args = parse_args(sys.argv[1:] if argv is None else argv)
    out = os.path.abspath(args.out or os.path.join("results", f"mission-seed{args.seed}"))
    os.makedirs(out, exist_ok=True)
    world_yaml = args.world_params or os.path.join(get_package_share_directory("uav_search_world"), "config", "world.yaml")
    agent_yaml = args.agent_params or os.path.join(get_package_share_directory("uav_search_agent"), "config", "agent.yaml")
    lock = DomainLock(args.domain_id)
    env = dict(os.environ, ROS_DOMAIN_ID=str(lock.domain))
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    fleet = list(range(1, args.uavs + 1))
    group = ProcessGroup(env)
    signal.signal(signal.SIGTERM, _terminate)
    t0 = time.monotonic()
    print(f"start: {args.uavs} UAVs, seed {args.seed}, {args.duration:g} s, {args.mode}, ROS_DOMAIN_ID={lock.domain}, "
          f"results in {out}", flush=True)
    code = 1
    try:
        world_argv = [executable("uav_search_world", "world"), "--ros-args", "--params-file", world_yaml,
                      "-p", f"seed:={args.seed}", "-p", f"duration:={float(args.duration)}",
                      "-p", f"mode:={args.mode}", "-p", f"scenario.uav_count:={args.uavs}", "-p", f"output_dir:={out}"]
        if args.scenario_file:
            world_argv += ["-p", f"scenario_file:={os.path.abspath(args.scenario_file)}"]
        extra = []
        if args.record is not None:
            bag = os.path.abspath(args.record or os.path.join(out, "recording"))
            steps = int(round(args.duration / _period(world_yaml)))
            record_yaml = os.path.join(get_package_share_directory("uav_search_tools"), "config", "record.yaml")
            group.start("recorder", [executable("uav_search_tools", "record"), "--ros-args",
                                     "--params-file", record_yaml, "-p", f"output:={bag}", "-p", f"storage:={args.storage}",
                                     "-p", f"fleet:={fleet}", "-p", f"steps:={steps}"],
                        os.path.join(out, "recorder.log"))
            extra = ["-p", "extra_subscribers:=1"]
        group.start("world", world_argv + extra, os.path.join(out, "world.log"))
        agent_extra = list(extra)
        if args.scenario_file:      # the agents learn the region X_T from the scenario
            region = [float(v) for v in Scenario.load(args.scenario_file).params.region]
            agent_extra += ["-p", f"estimator.region:={region}"]
        for i in fleet:
            group.start(f"uav{i}", [executable("uav_search_agent", "agent"), "--ros-args", "--params-file", agent_yaml,
                                    "-p", f"uav_id:={i}", "-p", f"fleet:={fleet}", "-p", f"planner:={args.planner}",
                                    *agent_extra, "-r", f"__ns:=/uav{i}"],
                        os.path.join(out, f"uav{i}.log"))
        code = _wait_for_the_end(group, out)
    except KeyboardInterrupt:
        print("start: interrupted; stopping every node", file=sys.stderr)
        code = 130
    finally:
        group.stop()
        lock.release()
    summary_path = os.path.join(out, "summary.json")
    if code == 0 and os.path.exists(summary_path):
        with open(summary_path) as f:
            summary = json.load(f)
        summary["launcher_wall_time"] = time.monotonic() - t0
        with open(summary_path, "w") as f:
            json.dump(summary, f, indent=2)
        print(json.dumps(summary, indent=2))
    elif code == 0:
        code = 1
        print("start: the world ended without a summary", file=sys.stderr)
    return code


if __name__ == "__main__":
    sys.exit(main())
