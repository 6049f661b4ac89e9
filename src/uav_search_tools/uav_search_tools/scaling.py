"""``benchmark --scaling``: how a mission's cost grows with the fleet and the region (prints figures).

For each preset (paper: 4 UAVs on 300 m; 8uav-600m; 16uav-1km), one seed, the SM-MPC:
  in-process (``runner.Mission``, in a fresh process per preset so that its peak RSS is its own):
    real-time factor, wall ms per step, per UAV-step estimator and MPC time (median, p99),
    the process's CPU time (start-up and scenario generation included) and peak RSS;
  multi-process lockstep (``start``): real-time factor, the world's step time (median over
    steps of ``all_in``: observations out to the last estimate, plan and control in), estimate
    and plan bytes per UAV per simulated second, and the CPU time and peak RSS of the world and
    of every agent (``getrusage(RUSAGE_SELF)``, which each node records itself at exit; start-up
    included), and the CPU seconds of all processes per simulated second, which a busy machine
    changes much less than the wall-time figures;
  multi-process realtime: missed controls (in total and per 1000 UAV-steps).
Prints one JSON row per case, then a markdown table. Not a test: nothing passes or fails.
"""
from concurrent.futures import ProcessPoolExecutor
import json
import multiprocessing
import os
import subprocess
import time

import numpy as np

from .presets import PRESETS, load_preset


def _area_km2(region):
    return round((region[2] - region[0]) * (region[3] - region[1]) / 1e6, 2)


def inprocess_case(preset_name, seed, duration):
    """One in-process mission on ``preset_name``; run it in a fresh process (``in_fresh_process``)."""
    from uav_search_agent.usage import process_usage
    from .runner import Mission, preset_mission, preset_scenario
    preset = load_preset(preset_name)
    mission = Mission(preset_scenario(preset, seed), preset_mission(preset, duration=duration))
    t0, violations = time.perf_counter(), 0
    for _ in range(mission.steps):
        violations += mission.step()["invariant_violations"]
    wall = time.perf_counter() - t0
    n = len(mission.agents)
    est, mpc = (np.array(mission.timing[k]) * 1e3 for k in ("estimator", "mpc"))
    return {"preset": preset_name, "run": "in-process", "uavs": n, "area_km2": _area_km2(preset.scenario.region),
            "seed": seed, "simulated_s": duration, "wall_s": round(wall, 2), "real_time_factor": round(duration / wall, 2),
            "step_ms": round(1e3 * wall / mission.steps, 1),
            "uav_step_ms": round(float(est.sum() + mpc.sum()) / (mission.steps * n), 2),
            "estimator_ms_median": round(float(np.median(est)), 2), "estimator_ms_p99": round(float(np.percentile(est, 99)), 2),
            "mpc_ms_median": round(float(np.median(mpc)), 2), "mpc_ms_p99": round(float(np.percentile(mpc, 99)), 2),
            "invariant_violations": violations, **process_usage()}


def in_fresh_process(fn, *args):
    """fn(*args) in a new interpreter (spawn), so that its getrusage figures are its own."""
    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
        return pool.submit(fn, *args).result()


def launcher_case(preset_name, seed, duration, mode, out):
    """One multi-process mission through ``start``; its figures from summary.json and the agents' stats."""
    from .processes import executable
    t0 = time.perf_counter()
    r = subprocess.run([executable("uav_search_tools", "start"), "--preset", preset_name, "--seed", str(seed),
                        "--duration", str(duration), "--mode", mode, "--out", out, "--no-figures", "--no-restart"],
                       capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise RuntimeError(f"start failed ({r.returncode}): {r.stderr[-2000:]}")
    with open(os.path.join(out, "summary.json")) as f:
        s = json.load(f)
    preset = load_preset(preset_name)
    uavs = len(s["agents"])
    steps = int(round(duration / preset.agent.dynamics.period))   # the world's; s["steps"] counts the measured ones
    agents = [a["usage"] for a in s["agents"].values()]
    return {"preset": preset_name, "run": f"multi-process {mode}", "uavs": uavs,
            "area_km2": _area_km2(preset.scenario.region), "seed": seed, "simulated_s": duration,
            "launcher_wall_s": round(wall, 2), "real_time_factor": round(s["real_time_factor"], 2),
            "step_ms": s["step_timing_ms_median"].get("all_in"),
            "missed_controls": s["missed_controls"],
            "missed_controls_per_1000_uav_steps": round(1000 * s["missed_controls"] / (steps * uavs), 2),
            "estimate_bytes": s["estimate_bytes"], "plan_bytes": s["plan_bytes"],
            "world_usage": s["usage"],
            "cpu_s_all_processes": round(s["usage"]["cpu_s"] + sum(a["cpu_s"] for a in agents), 2),
            "agent_cpu_s_median": round(float(np.median([a["cpu_s"] for a in agents])), 2),
            "agent_peak_rss_mib_max": max(a["peak_rss_mib"] for a in agents),
            "agent_peak_rss_mib_median": round(float(np.median([a["peak_rss_mib"] for a in agents])), 1),
            "invariant_violations": s["invariant_violations"], "rejections": s["rejections"]}


def _f(v, fmt="{:.1f}"):
    return "-" if v is None else fmt.format(v)


def _per_s(row, key):
    return f"{row[key] / row['simulated_s']:.2f}" if row.get(key) is not None else "-"


def table(rows):
    """Markdown: one line per preset, the in-process and multi-process figures side by side."""
    by = {(r["preset"], r["run"]): r for r in rows}
    out = ["| preset | UAVs | area (km^2) | in-process RTF | in-process ms/step | ms per UAV-step (est. + MPC) | "
           "in-process peak RSS (MiB) | lockstep RTF | lockstep step (ms) | CPU s per simulated s, in-process / "
           "lockstep (all processes) | estimate / plan B per UAV-s | world CPU s, peak RSS MiB | "
           "agent CPU s, peak RSS MiB (median / max) | realtime missed controls |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for p in dict.fromkeys(r["preset"] for r in rows):
        i, lock, rt = (by.get((p, k), {}) for k in ("in-process", "multi-process lockstep", "multi-process realtime"))
        any_row = i or lock or rt
        bytes_ = (f"{lock['estimate_bytes'].get('per_uav_per_second', 0):.0f} / "
                  f"{lock['plan_bytes'].get('per_uav_per_second', 0):.0f}") if lock else "-"
        world = f"{lock['world_usage']['cpu_s']:.1f}, {lock['world_usage']['peak_rss_mib']:.0f}" if lock else "-"
        agent = (f"{lock['agent_cpu_s_median']:.1f}, {lock['agent_peak_rss_mib_median']:.0f} / "
                 f"{lock['agent_peak_rss_mib_max']:.0f}") if lock else "-"
        cpu = f"{_per_s(i, 'cpu_s')} / {_per_s(lock, 'cpu_s_all_processes')}"
        missed = (f"{rt['missed_controls']} ({rt['missed_controls_per_1000_uav_steps']:.1f} per 1000)"
                  if rt else "-")
        out.append(f"| {p} | {any_row['uavs']} | {any_row['area_km2']:g} | {_f(i.get('real_time_factor'), '{:.2f}x')} | "
                   f"{_f(i.get('step_ms'))} | {_f(i.get('uav_step_ms'), '{:.2f}')} | {_f(i.get('peak_rss_mib'), '{:.0f}')} | "
                   f"{_f(lock.get('real_time_factor'), '{:.2f}x')} | {_f(lock.get('step_ms'))} | {cpu} | {bytes_} | {world} | "
                   f"{agent} | {missed} |")
    return "\n".join(out) + "\n"


def run_scaling(args):
    """Every case of the scaling benchmark; prints JSON rows as they come, then the table."""
    rows = []
    presets = args.presets or list(PRESETS)
    for p in presets:
        cases = [("in-process", lambda: in_fresh_process(inprocess_case, p, args.seed, args.duration))]
        if not args.in_process_only:
            cases += [(m, lambda m=m, d=d: launcher_case(p, args.seed, d, m, os.path.join(args.out, f"scaling-{p}-{m}")))
                      for m, d in (("lockstep", args.duration), ("realtime", args.realtime_duration or args.duration))]
        for _, case in cases:
            rows.append(case())
            print(json.dumps(rows[-1]), flush=True)
    print(table(rows), end="")
    return rows


def add_arguments(ap):
    ap.add_argument("--scaling", action="store_true", help="the scaling benchmark over the presets (scaling.py)")
    ap.add_argument("--presets", nargs="+", choices=PRESETS, default=None, help="with --scaling: these presets only")
    ap.add_argument("--realtime-duration", type=float, default=None,
                    help="with --scaling: simulated (= wall) seconds of each realtime mission (default: --duration)")
    ap.add_argument("--in-process-only", action="store_true", help="with --scaling: skip the multi-process runs")
