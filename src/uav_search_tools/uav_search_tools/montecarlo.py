"""``montecarlo``: R seeded runs of the paper's scenario (default 30, as Sec. VI),
SM-MPC and the lawnmower baseline on the same seeds, in parallel over the cores.

Results in one directory:
  runs/<planner>/seed<NNN>/   metrics.jsonl, summary.json, scenario.yaml of each run
  summary.json, summary.md    mean and spread of the time to detect all targets,
                              the area left at the end and the compute time
  curves.png/svg              Fig. 5 for both planners; map.png/svg: Fig. 4 of the
                              first seed at step 191 (as the paper's) or the last
Resumable: a run is published by renaming its finished directory, so a killed
Monte Carlo restarted with the same arguments redoes only the missing runs.
"""
import argparse
import json
import math
import os
import shutil
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed

from .mission_data import read_jsonl
from .runner import MissionParams, paper_scenario, run

PLANNERS = ("mpc", "lawnmower")
MAP_STEP = 191                                   # the paper's Fig. 4


def run_dir(out, planner, seed):
    return os.path.join(out, "runs", planner, f"seed{seed:03d}")


def one_run(out, planner, seed, duration, sets_steps):
    """Run one mission into a private directory, then publish it with one rename."""
    final = run_dir(out, planner, seed)
    tmp = os.path.join(os.path.dirname(final), f".{os.path.basename(final)}.tmp{os.getpid()}")
    shutil.rmtree(tmp, ignore_errors=True)
    _, summary, _ = run(paper_scenario(seed), MissionParams(duration=duration, planner=planner), tmp,
                        record_sets=bool(sets_steps), sets_steps=sets_steps)
    os.replace(tmp, final)
    return planner, seed, summary["compute_time"]


def pending(out, seeds, planners):
    for planner in planners:
        os.makedirs(os.path.join(out, "runs", planner), exist_ok=True)
        for entry in os.listdir(os.path.join(out, "runs", planner)):   # left by a killed run
            if entry.startswith("."):
                shutil.rmtree(os.path.join(out, "runs", planner, entry), ignore_errors=True)
    return [(p, s) for p in planners for s in seeds
            if not os.path.exists(os.path.join(run_dir(out, p, s), "summary.json"))]


class Progress:
    """One line on stderr: bar, runs done, elapsed, ETA from this session's pace."""

    def __init__(self, total, done, stream=sys.stderr):
        self.total, self.done, self.stream = total, done, stream
        self.t0, self.new = time.monotonic(), 0

    def update(self, label=""):
        self.done += 1
        self.new += 1
        elapsed = time.monotonic() - self.t0
        eta = elapsed / self.new * (self.total - self.done)
        bar = "#" * round(30 * self.done / self.total)
        self.stream.write(f"\r[{bar:<30}] {self.done}/{self.total} runs  elapsed {_hms(elapsed)}  "
                          f"ETA {_hms(eta)}  {label:<22}")
        self.stream.flush()

    def close(self):
        self.stream.write("\n")


def _hms(s):
    s = int(round(s))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"


def _stats(values):
    if not values:
        return {"n": 0}
    m = sum(values) / len(values)
    sd = math.sqrt(sum((v - m) ** 2 for v in values) / len(values))
    return {"n": len(values), "mean": round(m, 3), "std": round(sd, 3), "min": round(min(values), 3),
            "max": round(max(values), 3)}


def _read_json(path):
    with open(path) as f:
        return json.load(f)


def summarize_runs(out, seeds, planners):
    """What the runs show (deterministic) and what they cost (wall time)."""
    results, compute = {}, {}
    for planner in planners:
        sums = [_read_json(os.path.join(run_dir(out, planner, s), "summary.json")) for s in seeds]
        results[planner] = {
            "runs": len(sums),
            "all_targets_detected_runs": sum(1 for s in sums if s["time_all_detected"] is not None),
            "time_all_targets_detected_s": _stats([s["time_all_detected"] for s in sums
                                                   if s["time_all_detected"] is not None]),
            "targets_detected": _stats([float(s["targets_detected"]) for s in sums]),
            "unexplored_area_at_end_m2": _stats([s["unexplored_area_end"] for s in sums]),
            "invariant_violations": sum(s["invariant_violations"] for s in sums),
        }
        compute[planner] = {"compute_time_s": _stats([s["compute_time"] for s in sums])}
    return {"seeds": list(seeds), "results": results, "compute": compute}


def table(summary, duration):
    rows = ["| planner | runs | all targets detected | time to detect all (s) | targets detected | "
            f"area left at {duration:g} s (m^2) | compute time per run (s) |", "|---|---|---|---|---|---|---|"]
    for planner, r in summary["results"].items():
        t, a = r["time_all_targets_detected_s"], r["unexplored_area_at_end_m2"]
        c, d = summary["compute"][planner]["compute_time_s"], r["targets_detected"]
        rows.append(f"| {planner} | {r['runs']} | {r['all_targets_detected_runs']} | "
                    + (f"{t['mean']:.1f} ± {t['std']:.1f} [{t['min']:.1f}, {t['max']:.1f}]" if t["n"] else "-")
                    + f" | {d['mean']:.2f} | {a['mean']:.0f} ± {a['std']:.0f} | {c['mean']:.1f} ± {c['std']:.1f} |")
    return "\n".join(rows) + "\n"


def figures(out, seeds, planners):
    from . import figures as fig_mod
    from .mission_data import load_results
    runs = {p: [read_jsonl(os.path.join(run_dir(out, p, s), "metrics.jsonl")) for s in seeds] for p in planners}
    fig, _ = fig_mod.curves_figure(runs["mpc"], runs.get("lawnmower"))
    paths = fig_mod.save(fig, os.path.join(out, "curves"))
    data = load_results(run_dir(out, planners[0], seeds[0]))
    if data.sets:
        fig, _ = fig_mod.map_figure(data, 1)
        paths += fig_mod.save(fig, os.path.join(out, "map"))
    return paths


def parse_args(argv):
    ap = argparse.ArgumentParser(prog="montecarlo", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=30, help="number of seeds (paper: 30)")
    ap.add_argument("--first-seed", type=int, default=1)
    ap.add_argument("--duration", type=float, default=600.0)
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="parallel runs (default: the cores)")
    ap.add_argument("--no-baseline", action="store_true", help="SM-MPC only, no lawnmower runs")
    ap.add_argument("--no-figures", action="store_true")
    ap.add_argument("--out", default=os.path.join("results", "montecarlo"))
    args = ap.parse_args(argv)
    if args.runs < 1 or args.jobs < 1 or not args.duration > 0:
        ap.error("--runs and --jobs must be >= 1 and --duration > 0")
    return args


def main(argv=None):
    args = parse_args(sys.argv[1:] if argv is None else argv)
    seeds = list(range(args.first_seed, args.first_seed + args.runs))
    planners = PLANNERS[:1] if args.no_baseline else PLANNERS
    steps = int(round(args.duration / MissionParams().agent.dynamics.period))
    map_steps = {MAP_STEP if MAP_STEP < steps else steps - 1}
    todo = pending(args.out, seeds, planners)
    total = len(seeds) * len(planners)
    print(f"montecarlo: {total} runs ({len(todo)} to do, {total - len(todo)} done before) with {args.jobs} "
          f"job(s), results in {args.out}", flush=True)
    progress = Progress(total, total - len(todo))
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        futures = [pool.submit(one_run, args.out, p, s, args.duration,
                               map_steps if (p, s) == (planners[0], seeds[0]) else None) for p, s in todo]
        for f in as_completed(futures):
            planner, seed, _ = f.result()
            progress.update(f"{planner} seed {seed}")
    progress.close()
    summary = summarize_runs(args.out, seeds, planners)
    with open(os.path.join(args.out, "summary.json"), "w") as f:
        json.dump(summary, f, indent=2)
    with open(os.path.join(args.out, "summary.md"), "w") as f:
        f.write(table(summary, args.duration))
    print(table(summary, args.duration), end="")
    if not args.no_figures:
        print("montecarlo: figures " + ", ".join(figures(args.out, seeds, planners)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
