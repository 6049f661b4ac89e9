"""``attack``: issue 18's insider attacks, each on its own launcher (`start`) mission, multi-process.

One UAV's private key (``--liar``, default 2) is taken from the mission's keystore (<out>/keys) and an
insider process (insider_node.py) signs with it, with the project's own signing code:
  direct    "all explored" estimates (and records, with estimator.byzantine_tolerance >= 1) signed as
            the liar, on /uav<victim>/inbox/*
  relay     the same through the relay, on /uav<liar>/outbox/*
  mitm      a man in the middle: the liar's outbox is remapped to /uav<liar>/mitm/*; each of its
            estimates and records is re-signed without its targets and each plan's start moved 50 m
  far-plan  plans whose start state is 200 m from the liar's observed pose, through the relay
Each mission runs with ``--byzantine-tolerance`` f (estimator.byzantine_tolerance on the parameter file).
Printed per attack: the rejections (the world's and every agent's), the invariant violations per UAV
(the world's monitor) and of the honest UAVs, and the UAVs that named the liar. Not a test: nothing
here passes or fails. Exit code 2 (one line) for a set-up error.
"""
import argparse
import json
import os
import subprocess
import sys

from uav_search_agent.params_io import read_params_file, write_params_file

from . import start
from .flood import rejection_count
from .presets import mission_file
from .processes import ThisHost

ATTACKS = ("direct", "relay", "mitm", "far-plan")           # what insider_node.py does
REMAPPED = {"outbox/estimate": "mitm/estimate", "outbox/plan": "mitm/plan", "outbox/clears": "mitm/clears"}


class InsiderPlacement(ThisHost):
    """The launcher's processes on this machine, and the insider beside them: started with the first node
    (the keystore exists by then); with ``mitm`` the liar's outbox remapped to the insider's topics."""

    def __init__(self, attack, liar, victim, records, domain, out):
        self.attack, self.liar, self.victim, self.records = attack, liar, victim, records
        self.domain, self.out, self.insider = domain, out, None

    def argv(self, name, argv):
        if self.insider is None:
            env = dict(os.environ, ROS_DOMAIN_ID=str(self.domain))
            env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
            log = open(os.path.join(self.out, "insider.log"), "w")
            self.insider = subprocess.Popen(
                [sys.executable, "-m", "uav_search_tools.insider_node", self.attack, os.path.join(self.out, "keys"),
                 str(self.liar), str(self.victim), "1" if self.records else "0"], env=env, stdout=log,
                stderr=subprocess.STDOUT, start_new_session=True)
        if self.attack == "mitm" and name == f"uav{self.liar}":
            ns = f"/uav{self.liar}"
            argv = [*argv, *(a for old, new in REMAPPED.items() for a in ("-r", f"{ns}/{old}:={ns}/{new}"))]
        return argv

    def close(self):
        if self.insider is not None:
            self.insider.terminate()
            self.insider.wait()


def params_file(args, out):
    """<out>/attack-parameters.yaml: the parameter file with estimator.byzantine_tolerance = f."""
    values = read_params_file(args.params_file or mission_file())
    values["estimator.byzantine_tolerance"] = args.byzantine_tolerance
    path = os.path.join(out, "attack-parameters.yaml")
    write_params_file(path, values)
    return path


def run(attack, args, out):
    """Run one mission under ``attack``; its figures (``figures``)."""
    os.makedirs(out, exist_ok=True)
    argv = ["--seed", str(args.seed), "--duration", str(args.duration), "--mode", args.mode, "--out", out,
            "--planner", args.planner, "--params-file", params_file(args, out), "--no-figures",
            *(["--uavs", str(args.uavs)] if args.uavs else []),
            *(["--scenario-file", args.scenario_file] if args.scenario_file else [])]
    records = args.byzantine_tolerance >= 1
    start.run_mission(start.parse_args(argv), lambda names, domain, where: InsiderPlacement(
        attack, args.liar, args.victim, records, domain, where))
    return figures(out, args.liar)


def figures(out, liar):
    """{rejections, violations_by_uav, honest_violations, named_by} of a mission's summary.json."""
    with open(os.path.join(out, "summary.json")) as f:
        s = json.load(f)
    agents = s.get("agents", {})
    by_uav = {int(u): n for u, n in (s.get("invariant_violations_by_uav") or {}).items()}
    named_by = sorted(int(name[3:]) for name, a in agents.items() if (a.get("accused") or {}).get(str(liar)))
    rejected = rejection_count(s) + sum(rejection_count(a) for a in agents.values())
    return {"status": s.get("status"), "rejections": rejected,
            "violations": s.get("invariant_violations"), "violations_by_uav": by_uav,
            "honest_violations": sum(n for u, n in by_uav.items() if u != liar) if by_uav else None,
            "named_by": named_by}


def _parser():
    ap = argparse.ArgumentParser(prog="attack", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--attacks", nargs="+", choices=ATTACKS, default=list(ATTACKS))
    ap.add_argument("--byzantine-tolerance", type=int, default=1, help="f: estimator.byzantine_tolerance (default 1)")
    ap.add_argument("--liar", type=int, default=2, help="the UAV whose key is stolen (default 2)")
    ap.add_argument("--victim", type=int, default=1, help="the UAV the direct attack writes to (default 1)")
    ap.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep")
    ap.add_argument("--duration", type=float, default=40.0, help="simulated seconds per mission (default 40)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--uavs", type=int, default=None, help="number of UAVs (default: the paper's 4)")
    ap.add_argument("--planner", choices=("mpc", "lawnmower", "cover"), default="cover")
    ap.add_argument("--scenario-file", default=None, help="scenario YAML instead of --seed")
    ap.add_argument("--params-file", default=None, help="parameter file (default config/mission.yaml)")
    ap.add_argument("--out", default="results/attack")
    return ap


def main(argv=None):
    args = _parser().parse_args(sys.argv[1:] if argv is None else argv)
    if not 0 <= args.byzantine_tolerance <= 3 or args.liar == args.victim or min(args.liar, args.victim) < 1:
        print("attack: --byzantine-tolerance must be in [0, 3], --liar and --victim distinct UAV ids",
              file=sys.stderr)
        return 2
    rows = {}
    try:
        for attack in args.attacks:
            rows[attack] = f = run(attack, args, os.path.join(args.out, attack))
            print(f"attack {attack}, f = {args.byzantine_tolerance}, liar UAV {args.liar}: {f['status']}, "
                  f"rejections {f['rejections']}, violations by UAV {f['violations_by_uav'] or f['violations']}, "
                  f"honest {f['honest_violations']}, liar named by {f['named_by'] or 'nobody'}", flush=True)
    except (start.SetupError, ValueError, OSError) as exc:
        print(f"attack: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
