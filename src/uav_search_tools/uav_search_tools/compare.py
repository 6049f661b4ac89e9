"""``compare``: the planners (SM-MPC, lawnmower, cover) on the same seeds (paper scenario).

Runs the planners in-process on every seed (in parallel over the cores),
writes each run's metrics.jsonl and summary.json under ``--out``, and prints
a table: mean over seeds of phi(Xbar) at the checkpoints, of the targets
detected, of the time until all targets are detected, and the runs certified
(every UAV's phi(Xbar_i) <= 0.1% of the region) with their mean time to certify.
"""
import argparse
from concurrent.futures import ProcessPoolExecutor
import json
import os
import sys

import numpy as np

from uav_search_world.scenario import ScenarioParams, generate

from uav_search_agent.agent import PLANNERS

from .runner import MissionParams, run

CHECKPOINTS = (0.0, 150.0, 300.0, 450.0, 600.0)


def one(job):
    seed, planner, duration, out = job
    records, summary, _ = run(generate(seed, ScenarioParams()), MissionParams(duration=duration, planner=planner),
                              os.path.join(out, f"{planner}-seed{seed}"))
    by_time = {r["time"]: r for r in records}
    last = records[-1]
    at = {t: (by_time.get(t) or last)["unexplored_area"] for t in CHECKPOINTS if t <= duration}
    return planner, seed, at, summary


def table(results, duration):
    lines = []
    for planner in PLANNERS:
        rows = [r for r in results if r[0] == planner]
        if not rows:
            continue
        cps = [t for t in CHECKPOINTS if t <= duration]
        means = {t: np.mean([r[2][t] for r in rows]) for t in cps}
        detected = np.mean([r[3]["targets_detected"] for r in rows])
        times = [r[3]["time_all_detected"] for r in rows]
        done = [t for t in times if t is not None]
        lines.append(f"{planner:9s} seeds={len(rows):2d}  phi(Xbar) m^2 at " +
                     "  ".join(f"{t:.0f}s: {means[t]:8.0f}" for t in cps) +
                     f"  | targets detected {detected:.1f}/10, all detected in {len(done)}/{len(rows)} runs"
                     + (f" (mean {np.mean(done):.1f} s)" if done else "")
                     + _certified(rows)
                     + f"  | violations {sum(r[3]['invariant_violations'] for r in rows)}")
    return "\n".join(lines)


def _certified(rows):
    times = [r[3]["time_to_certify"] for r in rows if r[3]["time_to_certify"] is not None]
    return (f"  | certified {len(times)}/{len(rows)} runs" + (f" (mean {np.mean(times):.1f} s)" if times else ""))


def main(argv=None):
    ap = argparse.ArgumentParser(prog="compare", description=__doc__)
    ap.add_argument("--seeds", type=int, nargs="+", default=list(range(1, 11)))
    ap.add_argument("--duration", type=float, default=600.0)
    ap.add_argument("--planners", nargs="+", choices=PLANNERS, default=list(PLANNERS))
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--out", default=os.path.join("results", "compare"))
    args = ap.parse_args(sys.argv[1:] if argv is None else argv)
    jobs = [(s, p, args.duration, args.out) for p in args.planners for s in args.seeds]
    with ProcessPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        results = list(pool.map(one, jobs))
    text = table(results, args.duration)
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "table.txt"), "w") as f:
        f.write(text + "\n")
    with open(os.path.join(args.out, "checkpoints.json"), "w") as f:
        json.dump([{"planner": p, "seed": s, "unexplored_area": {f"{k:g}": v for k, v in at.items()},
                    "summary": summ} for p, s, at, summ in results], f, indent=1)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
