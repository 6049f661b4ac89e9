"""A mission's results on disk, ROS-free; one writer for the world node and the
in-process runner.

  scenario.yaml   the scenario, written when the mission starts
  metrics.jsonl   one record per step (truth.step_metrics), flushed every step
  sets.jsonl      every UAV's sets at chosen steps (WKB hex), for figures and ``verify``
  summary.json    written once, however the mission ended: ``status`` is
                  completed, interrupted or aborted, ``failed`` is true unless
                  it completed with no invariant violation

Nothing measured is lost: whatever stops a mission, what it had is on disk.
"""
import json
import os

from uav_search_agent.protocol.wire import encode

from .truth import summarize

STATUSES = ("completed", "interrupted", "aborted")


def sets_row(step, estimates):
    """{uav id: estimate (targets, unexplored)} as one sets.jsonl row."""
    return {"step": int(step), "uavs": {str(i): {
        "targets": {str(j): encode(x).hex() for j, x in sorted(e.targets.items())},
        "unexplored": [encode(e.unexplored.set_of(l)).hex() for l in range(len(e.unexplored))]}
        for i, e in sorted(estimates.items())}}


def outcome(summary, status):
    """``summary`` with its status and whether the mission failed."""
    if status not in STATUSES:
        raise ValueError(f"status must be one of {STATUSES}, got {status!r}")
    failed = status != "completed" or summary.get("invariant_violations", 0) > 0
    return dict(summary, status=status, failed=failed)


def mission_summary(status, records, scenario, period, wall, loop, metrics_errors=(), **figures):
    """summary.json of a mission that ended with ``status``: the Fig. 5 summary of
    its records (truth.summarize), the step loop's counts, then ``figures`` (the
    world's other counts). A mission whose metrics failed is at best aborted."""
    summary = summarize(records, scenario, wall, period)
    summary.update({"mode": loop.mode, "missed_controls": loop.missed_controls,
                    "missed_controls_by_uav": {str(i): n for i, n in sorted(loop.missed_by_uav.items())},
                    "control_timeouts": loop.timeouts, "lost_link": sorted(loop.lost), **figures})
    if metrics_errors:
        summary["metrics_errors"] = list(metrics_errors)
        status = "aborted" if status == "completed" else status
    return outcome(summary, status)


class ResultsWriter:
    """Writes into ``out_dir``; with an empty ``out_dir`` it writes nothing."""

    def __init__(self, out_dir, scenario):
        self.out_dir = out_dir
        self._metrics = self._sets = None
        if out_dir:
            os.makedirs(out_dir, exist_ok=True)
            scenario.save(os.path.join(out_dir, "scenario.yaml"))
            self._metrics = open(os.path.join(out_dir, "metrics.jsonl"), "w")

    def record(self, rec):
        if self._metrics:
            self._metrics.write(json.dumps(rec) + "\n")
            self._metrics.flush()

    def sets(self, row):
        if not self.out_dir:
            return
        if self._sets is None:
            self._sets = open(os.path.join(self.out_dir, "sets.jsonl"), "w")
        self._sets.write(json.dumps(row) + "\n")
        self._sets.flush()

    def finish(self, summary):
        """Write summary.json (atomically) and close the files."""
        for f in (self._metrics, self._sets):
            if f:
                f.close()
        self._metrics = self._sets = None
        if self.out_dir:
            path = os.path.join(self.out_dir, "summary.json")
            with open(path + ".tmp", "w") as f:
                json.dump(summary, f, indent=2)
            os.replace(path + ".tmp", path)
        return summary
