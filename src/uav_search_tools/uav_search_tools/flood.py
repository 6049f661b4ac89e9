"""``flood``: realtime missions under a flood, each beside a control run (prints issue 17's figures).

Per repeat, alternating: a control run, then one run per flood, each a launcher
(`start`) mission in realtime mode. A flooder process (flooder_node.py) joins the mission's domain
(the launcher prints it) and sends, until the mission ends:
  replay   genuine signed estimates it captured from the domain, UAV 1's onto
           /uav1/outbox/estimate and UAV 2's onto /uav1/inbox/estimate
  junk     small unsigned messages on every topic UAV 1's agent and the world
           subscribe for UAV 1
  unheard  the same junk on UAV 9's topics, which no node subscribes: what is
           left of the slowdown is the flooder's own CPU, not the receivers'
at ``--rate`` messages per second per topic, or as fast as one publisher can
(``--rate 0``). Printed per run and as median [min, max] per flood: the
real-time factor against the control run's, missed controls, steps measured of
steps flown, the flooder's CPU seconds, and the peak RSS growth of UAV 1 and of
the world over the control.
Goals (issue 17): RTF >= 0.95 of control, missed <= control + 2, every step
measured, RSS growth <= 20 MiB. Not a test: nothing here passes or fails.
"""
import argparse
import json
import os
import re
import statistics
import subprocess
import sys

from .processes import executable

FLOODS = ("replay", "junk", "unheard")          # flooder_node.py sends them


# --- one mission, its figures --------------------------------------------------------------
def run(flood, args, out):
    cmd = [executable("uav_search_tools", "start"), "--mode", "realtime", "--duration", str(args.duration),
           "--seed", str(args.seed), "--out", out, "--no-figures"]
    launcher = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    flood_proc = None
    for line in launcher.stdout:
        m = re.search(r"ROS_DOMAIN_ID=(\d+)", line)
        if m and flood and flood_proc is None:
            env = dict(os.environ, ROS_DOMAIN_ID=m.group(1))
            flood_proc = subprocess.Popen([sys.executable, "-m", "uav_search_tools.flooder_node", flood,
                                           str(args.rate)], env=env, stdout=subprocess.DEVNULL,
                                          stderr=subprocess.DEVNULL)
    launcher.wait()
    flooder_cpu = None
    if flood_proc is not None:
        flooder_cpu = cpu_seconds(flood_proc.pid)
        flood_proc.terminate()
        flood_proc.wait()
    return dict(figures(out, args.duration), flooder_cpu=flooder_cpu)


def cpu_seconds(pid):
    """User + system CPU seconds of a running process (/proc/PID/stat, fields 14 and 15)."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def rejection_count(summary):
    """Messages rejected in a summary (the world's or an agent's), every kind and reason."""
    return sum(n for kind, cats in summary.get("rejections", {}).items() if kind != "by_sender" for n in cats.values())


def figures(out, duration):
    with open(os.path.join(out, "summary.json")) as f:
        s = json.load(f)
    with open(os.path.join(out, "metrics.jsonl")) as f:
        measured = sum(1 for line in f if line.strip())
    rss = {name: s["agents"].get("uav1", {}).get("usage", {}).get("peak_rss_mib") if name == "uav1"
           else s["usage"]["peak_rss_mib"] for name in ("uav1", "world")}
    period = s["simulated_time"] / s["steps"] if s.get("steps") else None
    return {"rtf": s["real_time_factor"], "missed": s["missed_controls"], "measured": measured,
            "flown": int(round(duration / period)) if period else None, "rss": rss,
            "rejections": rejection_count(s) + rejection_count(s["agents"].get("uav1", {}))}


def mib(value):
    return "-" if value is None else f"{value:.1f} MiB"


def spread(values):
    values = [v for v in values if v is not None]
    return f"{statistics.median(values):.3g} [{min(values):.3g}, {max(values):.3g}]" if values else "-"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=30.0, help="simulated seconds per mission (default 30)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--rate", type=float, default=1000.0, help="messages per second per topic; 0: as fast as "
                                                              "one publisher can (default 1000)")
    ap.add_argument("--floods", nargs="+", choices=FLOODS, default=["replay", "junk"],
                    help="unheard: junk on topics no node subscribes (the flooder's own CPU)")
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--out", default="results/flood")
    args = ap.parse_args(argv)
    rows = {f: [] for f in FLOODS}
    for r in range(args.repeats):
        control = run(None, args, os.path.join(args.out, f"control-{r}"))
        print(f"control {r}: RTF {control['rtf']:.3f}, missed {control['missed']}, measured {control['measured']}",
              flush=True)
        for flood in args.floods:
            f = run(flood, args, os.path.join(args.out, f"{flood}-{r}"))
            row = {"rtf_ratio": f["rtf"] / control["rtf"], "extra_missed": f["missed"] - control["missed"],
                   "unmeasured": (f["flown"] or 0) - f["measured"], "rejections": f["rejections"],
                   "flooder_cpu_s": f["flooder_cpu"],
                   **{f"rss_{n}": (f["rss"][n] - control["rss"][n]) if f["rss"][n] and control["rss"][n] else None
                      for n in ("uav1", "world")}}
            rows[flood].append(row)
            print(f"{flood} {r}: RTF {f['rtf']:.3f} ({row['rtf_ratio']:.2f} of control), missed {f['missed']} "
                  f"(control {control['missed']}), measured {f['measured']} of {f['flown']}, rejections "
                  f"{f['rejections']}, flooder CPU {f['flooder_cpu']:.1f} s, RSS growth UAV 1 {mib(row['rss_uav1'])}, "
                  f"world {mib(row['rss_world'])}",
                  flush=True)
    rate = "max" if args.rate <= 0 else f"{args.rate:g}/s"
    print(f"\nmedian [min, max] over {args.repeats} repeats, {args.duration:g} s realtime, rate {rate}:")
    for flood in args.floods:
        cols = {k: spread([row[k] for row in rows[flood]]) for k in rows[flood][0]} if rows[flood] else {}
        print(f"  {flood}: " + ", ".join(f"{k} {v}" for k, v in cols.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
