"""``montecarlo``: R seeded runs of the paper's scenario (default 30, as Sec. VI),
every planner on the same seeds, on Dask distributed (engine.py): a local
cluster of ``--workers`` processes (default: the cores), or the running cluster
of ``--scheduler tcp://HOST:PORT`` (docs/montecarlo.md).

Planners: ``--planners`` (default: mpc lawnmower cover); ``--mpc-alpha1 A ...``
adds the SM-MPC with alpha1 = A in eq. (27) as the variant ``mpc-alpha1-A``
(the alpha1 sensitivity study; ``mpc`` itself is the paper's 0.002).

``--preset`` picks the scenario (config/presets/<name>.yaml; default the
paper's; the results then go to results/montecarlo-<preset>).
Results in one directory:
  runs/<planner>/seed<NNN>/   metrics.jsonl, summary.json, scenario.yaml of each run
  summary.json, summary.md    per planner: certified runs, time to certify, time to
                              detect all targets, phi(Xbar) at 150/300/600 s, compute time
  curves.png/svg              Fig. 5 for every planner; map.png/svg: Fig. 4 of the
                              first planner's first seed at step 191 (as the paper's)
Resumable: a run is published by renaming its finished directory, so a killed
Monte Carlo restarted with the same arguments redoes only the missing runs; a
worker that dies loses only its run, which the scheduler runs again elsewhere.

UAV faults for every run: ``--lose ID@S`` (its agent stops at S s for good),
``--join ID@S`` (its agent starts at S s), as inprocess; ``--stop-when-certified``
ends each run at its certificate (the time to certify is unchanged; the
unexplored area at later times is then the last value, truth.summarize).
"""
import argparse
import json
import math
import os
import sys
from dataclasses import replace
from functools import lru_cache

from uav_search_agent.agent import PLANNERS

from uav_search_world.link_faults import LinkFaultParams

from .engine import MissionSpec, add_engine_arguments, run_dir, run_pending
from .mission_data import read_jsonl
from .presets import DEFAULT as DEFAULT_PRESET, add_preset_argument, load_preset
from .runner import (MissionParams, add_byzantine_argument, add_fault_arguments, preset_mission,
                     with_byzantine_tolerance)

MAP_STEP = 191                                   # the paper's Fig. 4
ALPHA1 = "mpc-alpha1-"                           # prefix of the alpha1 variants of the SM-MPC
LOSS = "+loss"                                   # suffix of the lossy-relay variants
LABELS = {"mpc": "SM-MPC", "lawnmower": "lawnmower", "cover": "cover"}


def mission_params(name, duration, seed=0, preset=None):
    """MissionParams of a planner name: an agent.PLANNERS entry or mpc-alpha1-<A>,
    optionally with relay faults: <name>+loss<L> (loss probability L on every
    link between UAVs, seeded with the run's seed); on ``preset`` (a
    presets.Preset) if given, else on the defaults (the paper's)."""
    if LOSS in name:
        base, loss = name.split(LOSS)
        return replace(mission_params(base, duration, preset=preset), link=LinkFaultParams(loss=float(loss), seed=seed))
    params = preset_mission(preset, duration=duration) if preset else MissionParams(duration=duration)
    if name.startswith(ALPHA1):
        a = params.agent
        return replace(params, planner="mpc", agent=replace(a, mpc=replace(a.mpc, alpha1=float(name[len(ALPHA1):]))))
    if name not in PLANNERS:
        raise ValueError(f"planner must be one of {PLANNERS} or {ALPHA1}<alpha1>, got {name!r}")
    return replace(params, planner=name)


def label(name):
    if LOSS in name:
        base, loss = name.split(LOSS)
        return f"{label(base)}, {float(loss):.0%} loss"
    return LABELS.get(name, f"SM-MPC, alpha1 = {name[len(ALPHA1):]}" if name.startswith(ALPHA1) else name)


def spec(planner, seed, duration, preset_name=DEFAULT_PRESET, uavs=None, sets_steps=(), byzantine_tolerance=None,
         **options):
    """The engine.MissionSpec of one run: ``uavs`` the fleet size (default the
    preset's); ``options``: MissionParams fields set on every run (lose, join,
    stop_when_certified); ``byzantine_tolerance``: f, if given."""
    params = with_byzantine_tolerance(replace(mission_params(planner, duration, seed, _preset(preset_name)), **options),
                                      byzantine_tolerance)
    return MissionSpec(planner, seed, params, preset_name, uavs, frozenset(sets_steps))


@lru_cache(maxsize=None)
def _preset(name):
    return load_preset(name)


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

        def found(key):
            return [s[key] for s in sums if s.get(key) is not None]
        results[planner] = {
            "runs": len(sums),
            "certified_runs": len(found("time_to_certify")),
            "time_to_certify_s": _stats(found("time_to_certify")),
            "certified_exact_runs": len(found("time_to_certify_exact")),
            "time_to_certify_exact_s": _stats(found("time_to_certify_exact")),
            "all_targets_detected_runs": len(found("time_all_detected")),
            "time_all_targets_detected_s": _stats(found("time_all_detected")),
            "targets_detected": _stats([float(s["targets_detected"]) for s in sums]),
            "unexplored_area_at_m2": {t: _stats([s["unexplored_area_at"][t] for s in sums
                                                 if s["unexplored_area_at"].get(t) is not None])
                                      for t in ("150", "300", "600")},
            "unexplored_area_at_end_m2": _stats([s["unexplored_area_end"] for s in sums]),
            "invariant_violations": sum(s["invariant_violations"] for s in sums),
        }
        compute[planner] = {"compute_time_s": _stats([s["compute_time"] for s in sums])}
    return {"seeds": list(seeds), "results": results, "compute": compute}


def _spread(t, digits=1):
    return f"{t['mean']:.{digits}f} ± {t['std']:.{digits}f} [{t['min']:.{digits}f}, {t['max']:.{digits}f}]" if t["n"] else "-"


def table(summary, duration):
    rows = ["| planner | runs | certified | time to certify (s) | exactly empty | time to detect all (s) | "
            "phi(Xbar) at 150 / 300 / 600 s (m^2) | violations | compute time per run (s) |",
            "|---|---|---|---|---|---|---|---|---|"]
    for planner, r in summary["results"].items():
        c = summary["compute"][planner]["compute_time_s"]
        at = " / ".join(f"{a['mean']:.0f}" if a["n"] else "-" for a in r["unexplored_area_at_m2"].values())
        exact = r["time_to_certify_exact_s"]
        rows.append(f"| {planner} | {r['runs']} | {r['certified_runs']} | {_spread(r['time_to_certify_s'])} | "
                    f"{r['certified_exact_runs']}" + (f" (mean {exact['mean']:.1f} s)" if exact["n"] else "")
                    + f" | {_spread(r['time_all_targets_detected_s'])} ({r['all_targets_detected_runs']} runs) | "
                    f"{at} | {r['invariant_violations']} | {c['mean']:.1f} ± {c['std']:.1f} |")
    return "\n".join(rows) + "\n"


def figures(out, seeds, planners):
    from . import figures as fig_mod
    from .mission_data import load_results
    groups = [(label(p), [read_jsonl(os.path.join(run_dir(out, p, s), "metrics.jsonl")) for s in seeds])
              for p in planners]
    fig, _ = fig_mod.curves_figure(None, groups=groups)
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
    ap.add_argument("--planners", nargs="+", default=list(PLANNERS), help=f"any of {PLANNERS}")
    ap.add_argument("--mpc-alpha1", type=float, nargs="+", default=[], metavar="A",
                    help=f"also run the SM-MPC with alpha1 = A (named {ALPHA1}A)")
    ap.add_argument("--link-loss", type=float, nargs="+", default=[], metavar="L",
                    help="also run every planner with this loss probability on the relay (<planner>+loss<L>)")
    ap.add_argument("--no-figures", action="store_true")
    ap.add_argument("--stop-when-certified", action="store_true", help="end each run at its certificate")
    ap.add_argument("--uavs", type=int, default=None, help="number of UAVs (default: the preset's)")
    add_fault_arguments(ap)
    add_byzantine_argument(ap)
    add_preset_argument(ap)
    add_engine_arguments(ap)
    ap.add_argument("--out", default=None, help="results directory (default results/montecarlo, or "
                    "results/montecarlo-<preset> for another preset)")
    args = ap.parse_args(argv)
    if args.out is None:
        args.out = os.path.join("results", "montecarlo" + ("" if args.preset == DEFAULT_PRESET else f"-{args.preset}"))
    if args.runs < 1 or args.workers < 1 or not args.duration > 0:
        ap.error("--runs and --workers must be >= 1 and --duration > 0")
    bad = [p for p in args.planners if p not in PLANNERS]
    if bad:
        ap.error(f"--planners: unknown {bad}, choose from {PLANNERS}")
    if not all(math.isfinite(a) for a in args.mpc_alpha1):
        ap.error("--mpc-alpha1 values must be finite")
    if not all(0 <= x < 1 for x in args.link_loss):
        ap.error("--link-loss values must lie in [0, 1)")
    try:
        with_byzantine_tolerance(MissionParams(), args.byzantine_tolerance).agent.validate()
    except ValueError as e:
        ap.error(str(e))
    args.planners = list(dict.fromkeys(args.planners + [f"{ALPHA1}{a:g}" for a in args.mpc_alpha1]))
    args.planners += [f"{p}{LOSS}{x:g}" for x in args.link_loss for p in list(args.planners)]
    return args


def main(argv=None):
    args = parse_args(sys.argv[1:] if argv is None else argv)
    seeds = list(range(args.first_seed, args.first_seed + args.runs))
    planners = args.planners
    steps = int(round(args.duration / MissionParams().agent.dynamics.period))
    map_steps = {MAP_STEP if MAP_STEP < steps else steps - 1}
    options = dict(lose=tuple(args.lose), join=tuple(args.join), stop_when_certified=args.stop_when_certified)
    f = args.byzantine_tolerance
    specs = [spec(p, s, args.duration, args.preset, args.uavs, map_steps if (p, s) == (planners[0], seeds[0]) else (),
                  byzantine_tolerance=f, **options) for p in planners for s in seeds]
    _, failures = run_pending("montecarlo", args.out, specs, args.workers, args.scheduler,
                              f"preset {args.preset}, ")
    if failures:
        return 1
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
