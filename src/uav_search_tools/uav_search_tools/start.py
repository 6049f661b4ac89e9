"""``start``: the default search mission, world + one process per UAV on real DDS.

Starts ``lib/uav_search_world/world`` and N ``lib/uav_search_agent/agent``
processes, all with the one parameter file config/mission.yaml and the
scenario preset's (``--preset``: config/presets/<name>.yaml), under a
ROS_DOMAIN_ID no other run holds; shows the mission's progress on a terminal;
waits for it to end; stops every process (also on Ctrl-C or when a node dies);
and leaves the results in the output directory: metrics.jsonl, summary.json
(with its status: completed, interrupted or aborted), scenario.yaml, sets.jsonl,
the Fig. 4 map and Fig. 5 curves (map.png, curves.png) and one log per node.
Each mission gets its own keystore (<out>/keys: a key per participant, a new
mission id), and every message is signed and checked (docs/security.md). An
agent that dies is reported and restarted with the same id, up to
``--max-restarts`` times; the mission goes on without it meanwhile, and the
restarted agent rejoins through fusion. One that is not restarted (``--no-restart``,
its restarts used up, or it exited 2: a set-up error, whose reason is shown) is a
UAV lost: the fleet flies on, summary.json's ``lost_uavs`` and the final lines
name it and how it ended; if every UAV is lost the mission stops, aborted.
With ``--record``, a recorder node writes every topic to a rosbag2 recording;
the world and the agents wait for it before step 0, and the launcher waits for
it to hold the last step before stopping. Exit code: 0 if the mission
completed with the guarantee intact, 130 if interrupted, 2 for a set-up error
(one line: bad option or parameter file, unwritable output directory, a node
refusing its parameters), 1 otherwise.
"""
import argparse
import json
import math
import os
import signal
import sys
import time

from uav_search_agent.evidence import gather
from uav_search_agent.parameters import AgentNodeParams
from uav_search_agent.params_io import build, flatten, read_params_file, write_params_file
from uav_search_agent.protocol.signing import create_keystore
from uav_search_world.link_faults import LinkFaultParams
from uav_search_world.parameters import DOCS as WORLD_DOCS, WorldNodeParams
from uav_search_world.results import rebuilt_summary
from uav_search_world.scenario import Scenario

from .presets import add_preset_argument, load_preset, mission_file
from .processes import DomainLock, ProcessGroup, ThisHost, executable
from .progress import JsonlFollower, MissionProgress, human_summary


def build_parser(prog="start", description=__doc__):
    """The launcher's options (``netns`` adds its own to these)."""
    ap = argparse.ArgumentParser(prog=prog, description=description,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seed", type=int, default=1)
    add_preset_argument(ap)
    ap.add_argument("--uavs", type=int, default=None, help="number of UAVs (default: the preset's; paper: 4)")
    ap.add_argument("--duration", type=float, default=600.0, help="simulated seconds (paper: 600)")
    ap.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep")
    ap.add_argument("--planner", choices=("mpc", "lawnmower", "cover"), default="mpc")
    ap.add_argument("--scenario-file", default="", help="scenario YAML instead of --seed")
    ap.add_argument("--out", default=None, help="output directory (default results/mission-seed<seed>)")
    ap.add_argument("--params-file", default=None, help="parameter file (default: config/mission.yaml), loaded "
                    "before the preset's")
    ap.add_argument("--domain-id", type=int, default=None, help="ROS_DOMAIN_ID (default: a free one)")
    ap.add_argument("--record", nargs="?", const="", default=None, metavar="PATH",
                    help="record every topic to a rosbag2 recording (default <out>/recording)")
    ap.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap", help="recording format")
    ap.add_argument("--no-figures", action="store_true", help="do not write map.png and curves.png")
    ap.add_argument("--no-restart", action="store_true", help="do not restart an agent that dies: the UAV is lost "
                    "and the fleet flies on")
    ap.add_argument("--max-restarts", type=int, default=3, help="restarts per agent (default 3)")
    ap.add_argument("--control-timeout", type=float, default=None,
                    help="the world's control_timeout, s (default: the parameter file's)")
    ap.add_argument("--wait-timeout", type=float, default=None,
                    help="agents' wait_timeout, s (default: the parameter file's)")
    ap.add_argument("--link-loss", type=float, default=0.0, help="relay fault model: loss probability per copy")
    ap.add_argument("--link-delay", type=int, default=0, help="relay fault model: largest delay, steps")
    ap.add_argument("--link-duplication", type=float, default=0.0, help="relay fault model: duplication probability")
    ap.add_argument("--stop-when-certified", action="store_true",
                    help="end the mission (completed) at its first certified step (the world's stop_when_certified)")
    ap.add_argument("--wall-limit", type=float, default=None, metavar="S",
                    help="stop the mission (status interrupted) after S wall-clock seconds (default: no limit)")
    return ap


class SetupError(Exception):
    """A bad set-up, told in one line (exit code 2)."""


def parse_args(argv, ap=None):
    """The options; SetupError for a value out of its range or a bad parameter file."""
    ap = ap or build_parser()
    args = ap.parse_args(argv)
    try:
        if args.uavs is None:
            args.uavs = load_preset(args.preset, args.params_file).uav_count
    except (ValueError, OSError) as exc:
        raise SetupError(str(exc)) from None
    doc = WORLD_DOCS["duration"]
    if not (math.isfinite(args.duration) and doc.lo <= args.duration <= doc.hi):
        raise SetupError(f"--duration must be a number of seconds in {doc.range_text()}, got {args.duration:g}")
    if args.uavs < 1 or args.uavs > 64:
        raise SetupError("--uavs must be in [1, 64]")
    if args.wall_limit is not None and not (math.isfinite(args.wall_limit) and args.wall_limit > 0):
        raise SetupError("--wall-limit must be a finite number > 0")
    if args.max_restarts < 0:
        raise SetupError("--max-restarts must be >= 0")
    return args


def check_node_parameters(values, fleet):
    """The launcher-set parameters of the world and the agents in ``values`` (the
    mission's parameter file), checked as the nodes will: ValueError naming one."""
    for defaults, prefix, own in ((WorldNodeParams(), "", {"keystore": "-"}), (LinkFaultParams(), "link.", {}),
                                  (AgentNodeParams(), "", {"keystore": "-", "fleet": fleet, "uav_id": fleet[0]})):
        names = flatten(defaults, prefix)
        build(defaults, {**{k: v for k, v in values.items() if k in names}, **own}, prefix)


def _output_dir(args):
    """The output directory, created, writable and cleared of a previous mission's results."""
    out = os.path.abspath(args.out or os.path.join("results", f"mission-seed{args.seed}"))
    try:
        os.makedirs(out, exist_ok=True)
        probe = os.path.join(out, ".writable")
        with open(probe, "w"):
            pass
        os.remove(probe)
        for stale in ("summary.json", "metrics.jsonl", *[f"uav{i}.stats.json" for i in range(1, args.uavs + 1)]):
            if os.path.exists(os.path.join(out, stale)):
                os.remove(os.path.join(out, stale))
    except OSError as exc:
        raise SetupError(f"output directory {out}: {exc.strerror or exc}") from None
    return out


def _last_line(path):
    """The last non-empty line of a node's log: its reason, when it exits on a set-up error."""
    try:
        with open(path, errors="replace") as f:
            lines = [line.strip() for line in f if line.strip()]
    except OSError:
        return ""
    return lines[-1] if lines else ""


def _how_it_ended(rc):
    if rc < 0:
        return f"killed by {signal.Signals(-rc).name}" if -rc in signal.valid_signals() else f"killed by signal {-rc}"
    return f"exited with code {rc}"


def _wait_for_recorder(group, bag, timeout=120.0, linger=10.0):
    """The recorder's exit code once it exits; 0 if it closed the recording (rosbag2 writes
    metadata.yaml last) but is still there ``linger`` s later (then it is stopped: a process
    that hung after closing it); None after ``timeout`` s."""
    deadline, closed = time.monotonic() + timeout, None
    while time.monotonic() < deadline:
        rc = group.wait("recorder", timeout=0.5)
        if rc is not None:
            return rc
        if closed is None and os.path.exists(os.path.join(bag, "metadata.yaml")):
            closed = time.monotonic()
        if closed is not None and time.monotonic() - closed > linger:
            print(f"start: the recorder closed {bag} but did not exit; stopping it", file=sys.stderr)
            group.stop()
            return 0
    return None


def _wait_for_the_end(group, out, show, fleet, bag=None):
    """Exit code of the mission: the world's, once the recorder (if any; ``bag``, its
    recording) holds everything. Agents leave once the world says the mission is over, and the
    recorder once it holds the world's end and every step flown: those exits (code 0) are expected. An
    agent that dies before is restarted while ``fleet`` (a Fleet) allows, else
    lost; the mission stops (1, or 2 if each exited on a set-up error) once every
    UAV is lost, or when the recorder dies."""
    summary = os.path.join(out, "summary.json")
    ended = set()
    while True:
        name, rc = group.first_exit(ignore=ended | set(fleet.lost), on_poll=show)
        if name == "world":
            break
        if rc == 0 and (name == "recorder" or os.path.exists(summary)):
            ended.add(name)
            continue
        log = os.path.join(out, name + ".log")
        if name == "recorder":
            print(f"\nstart: the recorder {_how_it_ended(rc)}; stopping (see {log})", file=sys.stderr)
            return 1
        if fleet.may_restart(name, rc):
            fleet.restarts[name] += 1
            print(f"\nstart: {name} {_how_it_ended(rc)}; restarting it ({fleet.left(name)} restart(s) left; "
                  f"see {log})", file=sys.stderr)
            group.restart(name, log)
            continue
        fleet.lose(name, rc, _last_line(log))
        print(f"\nstart: {name} lost: {fleet.lost[name]}; the fleet flies on without it (see {log})",
              file=sys.stderr)
        if fleet.all_lost():
            print("start: every UAV is lost; stopping the mission (aborted)", file=sys.stderr)
            return 2 if set(fleet.codes.values()) == {2} else 1
    if rc != 0:
        if not os.path.exists(summary):
            print(f"start: the world {_how_it_ended(rc)} without a summary: {_last_line(os.path.join(out, 'world.log'))}",
                  file=sys.stderr)
        return rc
    if "recorder" in group.procs and "recorder" not in ended:
        rc = _wait_for_recorder(group, bag)
        if rc != 0:
            print(f"start: the recorder did not complete ({'timed out' if rc is None else f'code {rc}'}; see "
                  f"{os.path.join(out, 'recorder.log')})", file=sys.stderr)
            return 1
    return 0


def _terminate(signum, frame):
    raise KeyboardInterrupt


def _params_files(files):
    """--params-file arguments of every file, later files winning."""
    return [a for f in files for a in ("--params-file", f)]


def _node_argv(args, params_files, out, fleet, extra):
    """{process name: argv} of the world and the agents."""
    keys = os.path.join(out, "keys")
    create_keystore(keys, fleet, force=True)           # a new mission id, new keys
    extra = [*extra, "-p", f"keystore:={keys}"]
    world = [executable("uav_search_world", "world"), "--ros-args", *_params_files(params_files),
             "-p", f"seed:={args.seed}", "-p", f"duration:={float(args.duration)}", "-p", f"mode:={args.mode}",
             "-p", f"scenario.uav_count:={args.uavs}", "-p", f"output_dir:={out}",
             "-p", f"link.loss:={float(args.link_loss)}", "-p", f"link.max_delay:={args.link_delay}",
             "-p", f"link.duplication:={float(args.link_duplication)}", "-p", f"link.seed:={args.seed}", *extra,
             "-p", f"stop_when_certified:={str(args.stop_when_certified).lower()}",
             *(["-p", f"control_timeout:={float(args.control_timeout)}"] if args.control_timeout else [])]
    model = []
    if args.scenario_file:      # world and agents search the scenario's region X_T at its altitude
        scenario = Scenario.load(args.scenario_file).params
        world += ["-p", f"scenario_file:={os.path.abspath(args.scenario_file)}"]
        model = ["-p", f"estimator.region:={[float(v) for v in scenario.region]}",
                 "-p", f"estimator.search_area:='{scenario.search_area}'",
                 "-p", f"dynamics.altitude:={float(scenario.altitude)}"]
    procs = {"world": world + model}
    for i in fleet:
        procs[f"uav{i}"] = [executable("uav_search_agent", "agent"), "--ros-args", *_params_files(params_files),
                            "-p", f"uav_id:={i}", "-p", f"fleet:={fleet}", "-p", f"planner:={args.planner}",
                            "-p", f"stats_file:={os.path.join(out, f'uav{i}.stats.json')}",
                            *(["-p", f"wait_timeout:={float(args.wait_timeout)}"] if args.wait_timeout else []),
                            *model, *extra, "-r", f"__ns:=/uav{i}"]
    return procs


def _start_recorder(group, args, out, fleet, params_files, steps):
    bag = os.path.abspath(args.record or os.path.join(out, "recording"))
    group.start("recorder", [executable("uav_search_tools", "record"), "--ros-args", *_params_files(params_files),
                             "-p", f"output:={bag}", "-p", f"storage:={args.storage}", "-p", f"fleet:={fleet}",
                             "-p", f"steps:={steps}", "-p", f"keystore:={os.path.join(out, 'keys')}"],
                os.path.join(out, "recorder.log"))
    return bag


def _agent_stats(out):
    """What each agent measured (its step phases, late fusions, its rejections)."""
    stats = {}
    for name in sorted(os.listdir(out)):
        if name.endswith(".stats.json"):
            with open(os.path.join(out, name)) as f:
                stats[name.split(".")[0]] = json.load(f)
    return stats


class Fleet:
    """The agents' restarts (each up to ``budget``) and the UAVs lost: not
    restarted (no budget left, or exit code 2: a set-up error a restart repeats)."""

    def __init__(self, names, budget):
        self.names, self.budget = list(names), budget
        self.restarts = dict.fromkeys(self.names, 0)
        self.lost, self.codes = {}, {}          # name -> how it ended, its exit code

    def left(self, name):
        return self.budget - self.restarts[name]

    def may_restart(self, name, rc):
        return rc != 2 and self.left(name) > 0

    def lose(self, name, rc, last_line):
        why = ("a set-up error is not restarted" if rc == 2 else
               "not restarted (--no-restart)" if self.budget == 0 else f"its {self.budget} restart(s) used up")
        self.lost[name] = f"{_how_it_ended(rc)}, {why}" + (f": {last_line}" if rc == 2 and last_line else "")
        self.codes[name] = rc

    def all_lost(self):
        return len(self.lost) == len(self.names)


def _report(out, code, t0, figures, fleet, period):
    """Finish summary.json (the restarts, the UAVs lost: every one lost is an
    aborted mission; rebuilt from metrics.jsonl if the world died without it),
    write the figures, print the human summary; the final exit code."""
    path = os.path.join(out, "summary.json")
    if os.path.exists(path):
        with open(path) as f:
            summary = json.load(f)
    else:
        records = JsonlFollower(os.path.join(out, "metrics.jsonl")).new_records()     # whole lines only
        summary = rebuilt_summary(out, records, period, "the world ended without writing its summary: "
                                                        + _last_line(os.path.join(out, "world.log")))
        if summary is None:
            print("start: the world ended without a summary, and without a scenario.yaml", file=sys.stderr)
            return code if code > 0 else 1
        code = 130 if code == 130 else 1
    summary["launcher_wall_time"] = time.monotonic() - t0
    summary["restarts"], summary["lost_uavs"] = fleet.restarts, fleet.lost
    if fleet.all_lost():
        summary["status"], summary["failed"] = "aborted", True
    summary["agents"] = _agent_stats(out)
    summary["accused"] = gather(s.get("accused") for s in summary["agents"].values())    # evidence.py
    try:                           # on a full disk the world's summary stays, and the reason is printed
        if figures and summary.get("steps"):
            from .plot import mission_figures
            summary["figures"] = [os.path.basename(p) for p in mission_figures(out)]
        with open(path + ".tmp", "w") as f:
            json.dump(summary, f, indent=2)
        os.replace(path + ".tmp", path)
    except OSError as exc:
        print(f"start: could not add the launcher's figures to {path}: {exc.strerror} (the world's summary kept)",
              file=sys.stderr)
    print(human_summary(summary, out))
    for name, how in fleet.lost.items():
        print(f"  UAV lost: {name} ({how})")
    if code == 0 and summary.get("failed"):
        code = 1
    return code


class WallLimitReached(Exception):
    """The mission ran out of its wall-clock budget (--wall-limit)."""


def _process_names(args, fleet):
    return [*(["recorder"] if args.record is not None else []), "world", *[f"uav{i}" for i in fleet]]


def main(argv=None):
    try:
        return run_mission(parse_args(sys.argv[1:] if argv is None else argv))
    except SetupError as exc:
        print(f"start: {exc}", file=sys.stderr)
        return 2


def mission_parameters(args, out, preset):
    """<out>/parameters.yaml: the parameter file (mission.yaml or --params-file) with
    the overrides of ``preset`` (loaded on that file) applied, the one file every
    node of the mission loads. One file, because rcl lets a second --params-file
    win over the -p arguments (this launcher's --uavs, --seed, ...), where a
    single file yields to them."""
    path = os.path.join(out, "parameters.yaml")
    values = {**read_params_file(args.params_file or mission_file()), **preset.overrides}
    try:
        check_node_parameters(values, list(range(1, args.uavs + 1)))
    except ValueError as exc:
        raise SetupError(f"{args.params_file or mission_file()} (preset {preset.name}): {exc}") from None
    write_params_file(path, values)
    return path


def run_mission(args, placement_for=None):
    """Run the mission of ``args`` (see build_parser) to its end; the exit code.
    ``placement_for(names, domain, out)``: where each process (by name) runs, an
    object as processes.ThisHost (the default: all on this machine), closed at the end."""
    out = _output_dir(args)
    try:
        preset = load_preset(args.preset, args.params_file)
    except (ValueError, OSError) as exc:
        raise SetupError(str(exc)) from None
    params_files = [mission_parameters(args, out, preset)]
    lock = DomainLock(args.domain_id)
    env = dict(os.environ, ROS_DOMAIN_ID=str(lock.domain))
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    fleet = list(range(1, args.uavs + 1))
    try:
        placement = placement_for(_process_names(args, fleet), lock.domain, out) if placement_for else ThisHost()
    except BaseException:
        lock.release()
        raise
    group = ProcessGroup(env, placement)
    signal.signal(signal.SIGTERM, _terminate)
    t0 = time.monotonic()
    print(f"start: preset {args.preset}, {args.uavs} UAVs, seed {args.seed}, {args.duration:g} s, {args.mode}, "
          f"{args.planner}, "
          f"ROS_DOMAIN_ID={lock.domain}, results in {out}", flush=True)
    steps = preset.steps(args.duration)        # at the loaded file's period T
    progress = MissionProgress(steps, preset.agent.dynamics.period)
    follower = JsonlFollower(os.path.join(out, "metrics.jsonl"))

    def show():
        _show_new_records(follower, progress)
        if args.wall_limit is not None and time.monotonic() - t0 > args.wall_limit:
            raise WallLimitReached

    code = 1
    agents = Fleet([f"uav{i}" for i in fleet], 0 if args.no_restart else args.max_restarts)
    try:
        extra, bag = [], None
        if args.record is not None:
            bag = _start_recorder(group, args, out, fleet, params_files, steps)
            extra = ["-p", "extra_subscribers:=1"]
        for name, argv in _node_argv(args, params_files, out, fleet, extra).items():
            group.start(name, argv, os.path.join(out, f"{name}.log"))
        code = _wait_for_the_end(group, out, show, agents, bag)
    except KeyboardInterrupt:
        print("\nstart: interrupted; stopping every node (the world writes what it has)", file=sys.stderr)
        code = 130
    except WallLimitReached:
        print(f"\nstart: --wall-limit {args.wall_limit:g} s reached; stopping every node", file=sys.stderr)
        code = 1
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)       # a second Ctrl-C does not cut the clean-up short
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        group.stop()
        placement.close()
        lock.release()
        _show_new_records(follower, progress)
        progress.close()
    return _report(out, code, t0, not args.no_figures, agents, preset.agent.dynamics.period)


def _show_new_records(follower, progress):
    """The last records on disk, into the progress line."""
    for rec in follower.new_records():
        progress.update(rec)


if __name__ == "__main__":
    sys.exit(main())
