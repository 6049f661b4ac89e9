"""``campaign``: the reliability campaign, seeded missions through the Monte Carlo engine (engine.py).

Cells: every planner x relay x preset, and for the certifying planners
(lawnmower, cover) each of those again with UAV 2 lost at 60 s. Relays:
``clean``; ``faulty10`` (loss 10%, delay 0..1 step, duplication 5%);
``faulty30`` (loss 30%, delay 0..2 steps, duplication 10%), seeded with the
run's seed. Presets: paper, 8uav-600m, 16uav-1km (``--presets`` picks some),
each flown for its DURATION (``--duration`` for all); every mission stops
when certified. ``--missions N`` shares N over the cells in proportion to
their preset's WEIGHT (largest remainder), seeds 1..n in each cell: a bigger
campaign adds seeds and keeps a smaller one's runs (resumable, as montecarlo).

Prints per cell and in all: runs, invariant violations, certified share,
time to certify, CPU; then the campaign's wall time and CPU (this session:
the client and its local workers). Results: runs/<cell>/seed<NNN>/ (with
cost.json) and summary.md under ``--out`` (default results/campaign).
"""
import argparse
from dataclasses import dataclass, replace
import json
import os
import sys
import time

from uav_search_agent.agent import PLANNERS

from uav_search_world.link_faults import LinkFaultParams

from .engine import COST, MissionSpec, add_engine_arguments, cpu_of_this_process, run_dir, run_pending
from .presets import PRESETS, load_preset
from .progress import hms
from .runner import preset_mission

CAMPAIGN_PRESETS = ("paper", "8uav-600m", "16uav-1km")
DURATION = {"paper": 600.0, "8uav-600m": 1200.0, "16uav-1km": 1200.0}     # s (certified: 219, 408, 835 s)
WEIGHT = {"paper": 12, "8uav-600m": 2, "16uav-1km": 1}                     # missions per cell, relative
RELAYS = {"clean": LinkFaultParams(),
          "faulty10": LinkFaultParams(loss=0.1, max_delay=1, duplication=0.05),
          "faulty30": LinkFaultParams(loss=0.3, max_delay=2, duplication=0.1)}
CERTIFYING = ("lawnmower", "cover")
LOST = (2, 60.0)                                  # (UAV id, s): the UAV lost mid-mission


@dataclass(frozen=True)
class Cell:
    preset: str
    planner: str
    relay: str
    lost: bool

    @property
    def name(self):
        return f"{self.preset}+{self.planner}+{self.relay}" + (f"+lose{LOST[0]}@{LOST[1]:g}" if self.lost else "")

    def spec(self, seed, duration, preset):
        params = preset_mission(preset, duration=duration, planner=self.planner, stop_when_certified=True,
                                lose=(LOST,) if self.lost else (),
                                link=replace(RELAYS[self.relay], seed=seed))
        return MissionSpec(self.name, seed, params, self.preset)


def cells(presets=CAMPAIGN_PRESETS):
    return [Cell(p, planner, relay, lost) for p in presets for planner in PLANNERS for relay in RELAYS
            for lost in ((False, True) if planner in CERTIFYING else (False,))]


def allocate(missions, cell_list):
    """Missions per cell: ``missions`` shared in proportion to WEIGHT, largest remainder first."""
    weights = [WEIGHT.get(c.preset, 1) for c in cell_list]
    shares = [missions * w / sum(weights) for w in weights]
    counts = [int(x) for x in shares]
    for i in sorted(range(len(cell_list)), key=lambda i: (counts[i] - shares[i], i))[:missions - sum(counts)]:
        counts[i] += 1
    return counts


def specs(missions, presets=CAMPAIGN_PRESETS, duration=None):
    cell_list = cells(presets)
    loaded = {p: load_preset(p) for p in presets}
    return [c.spec(seed, duration or DURATION.get(c.preset, 600.0), loaded[c.preset])
            for c, n in zip(cell_list, allocate(missions, cell_list)) for seed in range(1, n + 1)]


def _read(path):
    with open(path) as f:
        return json.load(f)


def tally(out, spec_list):
    """Per cell (in campaign order): runs, violations, certified, time to certify, CPU."""
    rows = {}
    for s in spec_list:
        d = run_dir(out, s.variant, s.seed)
        summary, cost = _read(os.path.join(d, "summary.json")), _read(os.path.join(d, COST))
        r = rows.setdefault(s.variant, {"runs": 0, "violations": 0, "certified": 0, "certify_s": [], "cpu_s": 0.0})
        r["runs"] += 1
        r["violations"] += summary["invariant_violations"]
        if summary.get("time_to_certify") is not None:
            r["certified"] += 1
            r["certify_s"].append(summary["time_to_certify"])
        r["cpu_s"] += cost["cpu_s"]
    return rows


def table(rows):
    lines = ["| cell (preset+planner+relay[+UAV lost]) | runs | violations | certified | time to certify (s, mean) "
             "| CPU (s) |", "|---|---|---|---|---|---|"]
    every = {"runs": 0, "violations": 0, "certified": 0, "certify_s": [], "cpu_s": 0.0}
    for name, r in list(rows.items()) + [("all", every)]:
        if name != "all":
            for k in every:
                every[k] += r[k]
        mean = f"{sum(r['certify_s']) / len(r['certify_s']):.1f}" if r["certify_s"] else "-"
        lines.append(f"| {name} | {r['runs']} | {r['violations']} | {r['certified']} / {r['runs']} "
                     f"({r['certified'] / r['runs']:.0%}) | {mean} | {r['cpu_s']:.0f} |")
    return "\n".join(lines) + "\n"


def parse_args(argv):
    ap = argparse.ArgumentParser(prog="campaign", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--missions", type=int, default=1000, help="missions in all (default 1000)")
    ap.add_argument("--presets", nargs="+", default=list(CAMPAIGN_PRESETS), choices=PRESETS, metavar="PRESET",
                    help=f"presets (default: {' '.join(CAMPAIGN_PRESETS)})")
    ap.add_argument("--duration", type=float, default=None, help="s, every mission (default: the preset's DURATION)")
    ap.add_argument("--out", default=os.path.join("results", "campaign"))
    add_engine_arguments(ap)
    args = ap.parse_args(argv)
    if args.missions < 1 or args.workers < 1 or (args.duration is not None and not args.duration > 0):
        ap.error("--missions and --workers must be >= 1 and --duration > 0")
    return args


def main(argv=None):
    args = parse_args(sys.argv[1:] if argv is None else argv)
    t0, cpu0 = time.monotonic(), cpu_of_this_process()
    spec_list = specs(args.missions, tuple(dict.fromkeys(args.presets)), args.duration)
    ran, failures = run_pending("campaign", args.out, spec_list, args.workers, args.scheduler,
                                f"{len(cells(args.presets))} cells, ")
    done = [s for s in spec_list if os.path.exists(os.path.join(run_dir(args.out, s.variant, s.seed), COST))]
    text = table(tally(args.out, done)) + (
        f"\nthis session: {ran} missions in wall {hms(time.monotonic() - t0)}, "
        f"CPU {cpu_of_this_process() - cpu0:.0f} s (client and local workers)\n")
    with open(os.path.join(args.out, "summary.md"), "w") as f:
        f.write(text)
    print(text, end="")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
