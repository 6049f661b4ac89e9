"""``plot``: the paper's figures from a results directory or a rosbag2 recording.

  plot map --from DIR|BAG [--uav 1] [--step K] [--out STEM]   Fig. 4, PNG and SVG
  plot curves --from RUN [RUN ...] [--baseline RUN ...]        Fig. 5, PNG and SVG
  plot animation --from DIR|BAG [--uav 1] [--every 10] [--out FILE.gif|.mp4]

A results directory is what ``start``, ``inprocess`` or ``montecarlo`` write
(the map needs sets: ``inprocess --sets-steps K`` or a recording); a
recording is what ``start --record`` writes. For curves, a Monte Carlo
directory stands for all of its SM-MPC runs (with --baseline: its lawnmower runs).
"""
import argparse
import glob
import os
import sys

from .mission_data import is_recording, load, read_jsonl


def run_records(path, planner="mpc"):
    """Per-step records of every run under ``path``: a run, a recording, or a
    Monte Carlo directory (its runs of ``planner``)."""
    runs_dir = os.path.join(path, "runs", planner)
    if os.path.isdir(os.path.join(path, "runs")):
        return [read_jsonl(p) for p in sorted(glob.glob(os.path.join(runs_dir, "*", "metrics.jsonl")))]
    return [load(path).records]


def parse_args(argv):
    ap = argparse.ArgumentParser(prog="plot", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="figure", required=True)
    m = sub.add_parser("map", help="Fig. 4: map, tracks, hidden ground, one UAV's sets")
    m.add_argument("--from", dest="source", required=True)
    m.add_argument("--uav", type=int, default=1)
    m.add_argument("--step", type=int, default=None)
    m.add_argument("--out", default=None, help="output stem (default <source>/map)")
    c = sub.add_parser("curves", help="Fig. 5: mean and RMS band over runs")
    c.add_argument("--from", dest="source", nargs="+", required=True)
    c.add_argument("--baseline", nargs="+", default=None, help="lawnmower runs on the same seeds")
    c.add_argument("--labels", nargs="+", default=None,
                   help="one panel per --from source, with these labels (e.g. three planners on one seed)")
    c.add_argument("--planners", nargs="+", default=None,
                   help="Monte Carlo directories: one panel per planner (e.g. mpc lawnmower cover)")
    c.add_argument("--out", default=None, help="output stem (default <first source>/curves)")
    a = sub.add_parser("animation", help="GIF or MP4 of a mission")
    a.add_argument("--from", dest="source", required=True)
    a.add_argument("--uav", type=int, default=1)
    a.add_argument("--every", type=int, default=10, help="one frame every N steps")
    a.add_argument("--fps", type=int, default=8)
    a.add_argument("--out", default=None, help="default <source>/mission.gif")
    for p in (m, c):
        p.add_argument("--formats", nargs="+", choices=("png", "svg", "pdf"), default=["png", "svg"])
    return ap.parse_args(argv)


def mission_figures(out_dir, uav=1, formats=("png",)):
    """Fig. 4 (map, at the last step with sets) and Fig. 5 (curves) of one mission's
    results directory, written into it; returns the paths."""
    from . import figures
    data = load(out_dir)
    paths = list(figures.save(figures.map_figure(data, uav)[0], os.path.join(out_dir, "map"), formats))
    paths += figures.save(figures.curves_figure([data.records])[0], os.path.join(out_dir, "curves"), formats)
    return paths


def _default(source, name):
    """Beside a recording, inside a results directory."""
    base = os.path.dirname(os.path.abspath(source)) if is_recording(source) else source
    return os.path.join(base, name)


def main(argv=None):
    args = parse_args(sys.argv[1:] if argv is None else argv)
    from . import figures
    if args.figure == "map":
        data = load(args.source, {args.step} if args.step is not None else "last")
        fig, content = figures.map_figure(data, args.uav, args.step)
        paths = figures.save(fig, args.out or _default(args.source, "map"), args.formats)
        print(f"plot: map of UAV {args.uav} at step {content['step']}: {', '.join(paths)}")
    elif args.figure == "curves":
        if args.labels:
            if len(args.labels) != len(args.source):
                raise SystemExit("plot: --labels needs one label per --from source")
            groups = [(name, run_records(s)) for name, s in zip(args.labels, args.source)]
            runs = [r for _, g in groups for r in g]
            fig, _ = figures.curves_figure(None, groups=groups)
        elif args.planners:
            from .montecarlo import label
            groups = [(label(p), [r for s in args.source for r in run_records(s, p)]) for p in args.planners]
            runs = [r for _, g in groups for r in g]
            fig, _ = figures.curves_figure(None, groups=groups)
        else:
            runs = [r for s in args.source for r in run_records(s)]
            baseline = [r for s in args.baseline for r in run_records(s, "lawnmower")] if args.baseline else None
            fig, _ = figures.curves_figure(runs, baseline)
        paths = figures.save(fig, args.out or _default(args.source[0], "curves"), args.formats)
        print(f"plot: curves over {len(runs)} run(s): {', '.join(paths)}")
    else:
        from .animation import animate
        out = args.out or _default(args.source, "mission.gif")
        every = max(1, args.every)
        data = load(args.source, lambda k: k % every == 0)      # the frames' steps
        steps = animate(data, out, args.uav, every, args.fps)
        print(f"plot: {len(steps)} frames: {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
