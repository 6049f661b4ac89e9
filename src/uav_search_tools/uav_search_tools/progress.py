"""What a person sees while a mission runs and when it ends (ROS-free).

``MissionProgress`` keeps one live line on a terminal (simulated time, steps
per second, ETA, area left, targets found, violations) and is silent when the
stream is not a terminal. ``human_summary`` is the few lines printed at the
end; the whole JSON stays in summary.json.
"""
import json
import os
import sys
import time


def hms(seconds):
    s = int(round(seconds))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"


class MissionProgress:
    def __init__(self, steps, period, stream=sys.stderr, enabled=None, min_interval=0.2):
        self.steps, self.period, self.stream = steps, period, stream
        self.enabled = stream.isatty() if enabled is None else enabled
        self.min_interval = min_interval
        self.t0 = self.t_last = None
        self.shown = False

    def update(self, rec):
        """Show the per-step record ``rec`` (truth.step_metrics)."""
        now = time.monotonic()
        if self.t0 is None:
            self.t0 = now
        done = rec["step"] + 1
        if not self.enabled or (self.t_last is not None and now - self.t_last < self.min_interval
                                and done < self.steps):
            return
        self.t_last = now
        rate = done / max(now - self.t0, 1e-9)
        eta = (self.steps - done) / rate if rate > 0 else 0.0
        line = (f"t {done * self.period:6.1f}/{self.steps * self.period:g} s  {rate:6.1f} steps/s  ETA {hms(eta)}  "
                f"area left {rec['unexplored_area']:8.0f} m^2  targets {rec['targets_detected']}  "
                f"violations {rec['invariant_violations']}")
        self.stream.write("\r" + line + "\033[K")
        self.stream.flush()
        self.shown = True

    def close(self):
        if self.shown:
            self.stream.write("\n")
            self.stream.flush()


class JsonlFollower:
    """The complete lines appended to a JSON-lines file since the last call."""

    def __init__(self, path):
        self.path, self.offset, self.partial = path, 0, ""

    def new_records(self):
        if not os.path.exists(self.path):
            return []
        with open(self.path) as f:
            f.seek(self.offset)
            chunk = f.read()
            self.offset = f.tell()
        lines = (self.partial + chunk).split("\n")
        self.partial = lines.pop()
        return [json.loads(line) for line in lines if line.strip()]


def human_summary(summary, out_dir=None):
    """A few lines a person reads at the end of a mission: how it ended and why,
    the steps never measured, the UAVs absent, then the figures."""
    status = summary.get("status", "completed")
    verdict = ("FAILED" if summary.get("failed") else "ok") + (", INCOMPLETE" if summary.get("complete") is False else "")
    lines = [f"mission {status} ({verdict}): {summary.get('steps', 0)} steps, "
             f"{summary.get('simulated_time', 0):g} s simulated"]
    if summary.get("reason"):
        lines.append(f"  ended: {summary['reason']}")
    if summary.get("rebuilt_from"):
        lines.append(f"  incomplete: the world died; this summary was rebuilt from the {summary['steps']} steps "
                     f"in {summary['rebuilt_from']} (what was flown after them is unknown)")
    elif summary.get("complete") is False:
        lines.append(f"  incomplete: {summary['unmeasured_steps']} of {summary.get('steps_flown', '?')} steps flown "
                     f"never measured (the first: step {summary['first_unmeasured_step']}); the invariant was not "
                     "checked on them")
    for uav, why in sorted(summary.get("absent_uavs", {}).items(), key=lambda kv: int(kv[0])):
        lines.append(f"  UAV {uav} absent: {why}")
    found, targets = summary.get("targets_detected", 0), summary.get("targets", 0)
    when = summary.get("time_all_detected")
    lines.append(f"  targets found: {found} of {targets}" + (f", all by {when:g} s" if when is not None else ""))
    if summary.get("time_to_certify") is not None:
        lines.append(f"  region certified (unexplored area <= threshold) at {summary['time_to_certify']:g} s")
    else:
        area = summary.get("unexplored_area_end")
        lines.append(f"  area left unexplored: {area:.0f} m^2" if area is not None else "  area left: unknown")
    lines.append(f"  invariant violations: {summary.get('invariant_violations', 0)}")
    rtf = summary.get("real_time_factor")
    if rtf:
        lines.append(f"  real-time factor: {rtf:.1f}x")
    if summary.get("missed_controls"):
        lines.append(f"  missed controls: {summary['missed_controls']}")
    if out_dir:
        lines.append(f"  results: {out_dir} (summary.json, metrics.jsonl{', figures' if summary.get('figures') else ''})")
    return "\n".join(lines)


class RunsProgress:
    """One line on stderr for a batch of runs: bar, runs done, elapsed, ETA from this session's pace."""

    def __init__(self, total, done, stream=sys.stderr):
        self.total, self.done, self.stream = total, done, stream
        self.t0, self.new = time.monotonic(), 0

    def update(self, label=""):
        self.done += 1
        self.new += 1
        elapsed = time.monotonic() - self.t0
        eta = elapsed / self.new * (self.total - self.done)
        bar = "#" * round(30 * self.done / self.total)
        self.stream.write(f"\r[{bar:<30}] {self.done}/{self.total} runs  elapsed {hms(elapsed)}  "
                          f"ETA {hms(eta)}  {label:<22}")
        self.stream.flush()

    def close(self):
        self.stream.write("\n")
