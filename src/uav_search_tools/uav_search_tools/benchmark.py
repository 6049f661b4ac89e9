"""``benchmark``: speed and memory of the in-process paper mission (prints figures).

Runs the paper's scenario (4 UAVs, 7 obstacles, 10 targets, L = 8, h = 2) for
``--duration`` simulated seconds on each seed and prints: wall time,
real-time factor (simulated s per wall s), per UAV-step time of estimator and
MPC (median, p99), the time spent in metrics/invariant checks, peak RSS,
vertex counts of Xbar over time, and the WKB bytes of the sets each UAV shares
per step (median, max, per second). ``--full-every 1 20`` runs each seed once
per value of sharing.full_every, side by side (1: full estimates, as before
deltas); with ``--launcher``, the world's serialized estimate_bytes instead.
``--scaling``: the same figures and the multi-process system's on every
scenario preset (scaling.py). Not a test: nothing here passes or fails.
"""
import argparse
from dataclasses import replace
import json
import os
import resource
import sys
import time

import numpy as np

from uav_search_world.scenario import ScenarioParams, generate

from uav_search_agent.agent import AgentParams
from uav_search_agent.estimation.estimate_delta import SharingParams

from .runner import Mission, MissionParams
from .scaling import add_arguments as add_scaling_arguments, run_scaling


def bench_one(seed, duration, planner, check, full_every=SharingParams().full_every):
    agent = replace(AgentParams(), sharing=SharingParams(full_every=full_every))
    mission = Mission(generate(seed, ScenarioParams()), MissionParams(duration=duration, planner=planner,
                                                                     check_invariant=check, agent=agent))
    vertices, t0 = [], time.perf_counter()
    for k in range(mission.steps):
        mission.step()
        if k % 120 == 0:
            vertices.append((k * mission.period, max(a.estimator.unexplored.vertex_count(l)
                                                     for a in mission.agents.values() for l in range(8))))
    wall = time.perf_counter() - t0
    est, mpc = np.array(mission.timing["estimator"]) * 1e3, np.array(mission.timing["mpc"]) * 1e3
    method = (est.sum() + mpc.sum()) / 1e3
    sent = np.array(mission.estimate_bytes)
    return {"seed": seed, "planner": planner, "full_every": full_every, "simulated_s": duration, "wall_s": round(wall, 2),
            "real_time_factor": round(duration / wall, 1),
            "method_s": round(method, 2), "method_real_time_factor": round(duration / method, 1),
            "estimator_ms_median": round(float(np.median(est)), 3), "estimator_ms_p99": round(float(np.percentile(est, 99)), 3),
            "mpc_ms_median": round(float(np.median(mpc)), 3), "mpc_ms_p99": round(float(np.percentile(mpc, 99)), 3),
            "estimate_wkb_bytes": {"median": float(np.median(sent)), "max": int(sent.max()),
                                   "per_uav_per_second": round(float(sent.mean()) / mission.period)},
            "max_vertices_per_cone_over_time": vertices}


def params_with_full_every(full_every, out):
    """A copy of config/mission.yaml with sharing.full_every set; its path."""
    from ament_index_python.packages import get_package_share_directory
    src = os.path.join(get_package_share_directory("uav_search_tools"), "config", "mission.yaml")
    with open(src) as f:
        text = f.read()
    key = "sharing: {full_every: "
    start = text.index(key) + len(key)
    os.makedirs(out, exist_ok=True)
    path = os.path.join(out, f"mission-full_every{full_every}.yaml")
    with open(path, "w") as f:
        f.write(text[:start] + str(int(full_every)) + text[text.index("}", start):])
    return path


def bench_launcher(seed, duration, mode, out, full_every=SharingParams().full_every):
    """The mission as separate processes on DDS, through the ``start`` executable."""
    from .processes import executable
    import subprocess
    t0 = time.perf_counter()
    r = subprocess.run([executable("uav_search_tools", "start"), "--seed", str(seed), "--duration", str(duration),
                        "--mode", mode, "--out", out, "--no-figures",
                        "--params-file", params_with_full_every(full_every, out)], capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise RuntimeError(f"start failed ({r.returncode}): {r.stderr[-2000:]}")
    with open(f"{out}/summary.json") as f:
        s = json.load(f)
    steps = max(1, s["steps"])
    return {"seed": seed, "mode": mode, "full_every": full_every, "simulated_s": duration,
            "launcher_wall_s": round(wall, 2),
            "mission_wall_s": round(s["compute_time"], 2), "real_time_factor": round(s["real_time_factor"], 2),
            "controls_missed_per_1000_steps": round(1000 * s["missed_controls"] / (steps * 4), 2),
            "step_timing_ms_median": s["step_timing_ms_median"], "estimate_bytes": s["estimate_bytes"],
            "relay_hold_ms": s["relay_hold_ms"],
            "invariant_violations": s["invariant_violations"], "rejections": s["rejections"]}


def main(argv=None):
    ap = argparse.ArgumentParser(prog="benchmark", description=__doc__)
    ap.add_argument("--seeds", type=int, nargs="+", default=[1])
    ap.add_argument("--duration", type=float, default=None, help="simulated s per case (default 600; 60 with --scaling)")
    ap.add_argument("--planner", choices=("mpc", "lawnmower", "cover"), default="mpc")
    ap.add_argument("--no-invariant", action="store_true", help="skip the per-step ground-truth check")
    ap.add_argument("--launcher", choices=("lockstep", "realtime"), default=None,
                    help="benchmark the multi-process system (start) in this mode instead")
    ap.add_argument("--full-every", type=int, nargs="+", default=[SharingParams().full_every],
                    help="sharing.full_every values to run side by side (1: full estimates every step)")
    ap.add_argument("--out", default="results/benchmark")
    add_scaling_arguments(ap)
    args = ap.parse_args(sys.argv[1:] if argv is None else argv)
    if args.duration is None:
        args.duration = 60.0 if args.scaling else 600.0
    if args.scaling:
        args.seed = args.seeds[0]
        run_scaling(args)
        return 0
    if args.launcher:
        for seed in args.seeds:
            for n in args.full_every:
                out = f"{args.out}/{args.launcher}-seed{seed}-full_every{n}"
                print(json.dumps(bench_launcher(seed, args.duration, args.launcher, out, n)), flush=True)
        return 0
    rows = []
    for seed in args.seeds:
        for n in args.full_every:
            row = bench_one(seed, args.duration, args.planner, not args.no_invariant, n)
            rows.append(row)
            print(json.dumps(row), flush=True)
    rss_mib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"paper mission in-process: {len(rows)} seed(s) x {args.duration:g} s; "
          f"real-time factor median {np.median([r['real_time_factor'] for r in rows]):.1f}x "
          f"(method only {np.median([r['method_real_time_factor'] for r in rows]):.1f}x, the paper's Matlab: 0.28x); "
          f"MPC p99 {max(r['mpc_ms_p99'] for r in rows):.1f} ms; peak RSS {rss_mib:.0f} MiB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
