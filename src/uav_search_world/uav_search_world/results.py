"""A mission's results on disk, ROS-free; one writer for the world node and the
in-process runner.

  scenario.yaml   the scenario, written when the mission starts
  metrics.jsonl   one record per step (truth.step_metrics), flushed every step
  sets.jsonl      every UAV's sets at chosen steps (WKB hex), for figures and ``verify``
  summary.json    written once, however the mission ended (``outcome``); its
                  space is taken when the mission starts (durable_files.ReservedFile)

Nothing measured is lost: whatever stops a mission, what it had is on disk. A
result file that cannot be written (a full disk, a read-only or failing one)
ends the mission: ``failure`` is the one-line reason with the path, the files
keep their whole lines, and the summary says ``aborted`` with that reason.
"""
import os

import yaml

from uav_search_agent.durable_files import LineFile, ReservedFile, WriteFailure
from uav_search_agent.protocol.wire import encode

from .scenario import Scenario
from .truth import summarize

STATUSES = ("completed", "interrupted", "aborted")
ABSENT_SHARE = 0.2          # a UAV without its control in more of the steps flown is named absent


def sets_row(step, estimates):
    """{uav id: estimate (targets, unexplored)} as one sets.jsonl row."""
    return {"step": int(step), "uavs": {str(i): {
        "targets": {str(j): encode(x).hex() for j, x in sorted(e.targets.items())},
        "unexplored": [encode(e.unexplored.set_of(l)).hex() for l in range(len(e.unexplored))]}
        for i, e in sorted(estimates.items())}}


def outcome(summary, status):
    """``summary`` with its status and whether the mission failed: ``failed`` is
    false only for a mission that completed (its whole duration, or until its
    certificate), every step it flew measured, with no invariant violation."""
    if status not in STATUSES:
        raise ValueError(f"status must be one of {STATUSES}, got {status!r}")
    failed = (status != "completed" or summary.get("invariant_violations", 0) > 0
              or summary.get("complete") is False)
    return dict(summary, status=status, failed=failed)


def mission_summary(status, records, scenario, period, wall, loop, metrics_errors=(), unmeasured=(), flown=0,
                    reason="", **figures):
    """summary.json of a mission that ended with ``status`` (and why: ``reason``):
    the Fig. 5 summary of its records (truth.summarize), the step loop's counts,
    the steps flown but never measured (``unmeasured``: the mission is then not
    ``complete``), the UAVs that were absent (``absent_uavs``), then ``figures``
    (the world's other counts). A mission whose metrics failed is at best aborted."""
    summary = summarize(records, scenario, wall, period)
    summary.update({"mode": loop.mode, "missed_controls": loop.missed_controls,
                    "missed_controls_by_uav": {str(i): n for i, n in sorted(loop.missed_by_uav.items())},
                    "control_timeouts": loop.timeouts, "lost_link": sorted(loop.lost),
                    "lost_link_steps": {str(i): n for i, n in sorted(loop.lost_steps.items())},
                    "absent_uavs": absent_uavs(loop, flown), "steps_flown": flown,
                    "complete": not unmeasured, "unmeasured_steps": len(unmeasured),
                    "first_unmeasured_step": unmeasured[0] if unmeasured else None, **figures})
    if metrics_errors:
        summary["metrics_errors"] = list(metrics_errors)
        if status == "completed":
            status, reason = "aborted", f"the metrics failed: {metrics_errors[0]}"
    return outcome(dict(summary, reason=reason), status)


def rebuilt_summary(out_dir, records, period, reason):
    """summary.json of a mission whose world died before writing it (kill -9): the
    Fig. 5 summary of ``records`` (the whole lines of its metrics.jsonl) and its
    scenario.yaml, ``aborted`` and not ``complete`` (what was flown after the last
    record is unknown), with ``reason``; None when not even the scenario was written."""
    try:
        scenario = Scenario.load(os.path.join(out_dir, "scenario.yaml"))
    except (OSError, ValueError, KeyError, TypeError, yaml.YAMLError):
        return None
    summary = summarize(records, scenario, 0.0, period)
    summary.update(complete=False, rebuilt_from="metrics.jsonl", reason=reason)
    return outcome(summary, "aborted")


def absent_uavs(loop, flown):
    """{uav: why} of the UAVs that never sent a control in the ``flown`` steps, or were
    without one (lost-link, late or silent) in more than ABSENT_SHARE of them."""
    out = {}
    for i in loop.ids:
        missed, lost = loop.missed_by_uav.get(i, 0), loop.lost_steps.get(i, 0)
        if flown and missed >= flown:
            out[str(i)] = "never flew (no control)"
        elif flown and missed > ABSENT_SHARE * flown:
            out[str(i)] = f"no control in {missed / flown:.0%} of the steps (lost-link in {lost / flown:.0%})"
    return out


class ResultsWriter:
    """Writes into ``out_dir``; with an empty ``out_dir`` it writes nothing. Its
    set-up (the directory, the summary's space, scenario.yaml) raises ValueError
    naming the problem: a set-up error."""

    def __init__(self, out_dir, scenario):
        self.out_dir, self.failure = out_dir, None
        self._metrics = self._sets = self._summary = None
        if out_dir:
            try:
                os.makedirs(out_dir, exist_ok=True)
                self._summary = ReservedFile(os.path.join(out_dir, "summary.json"))
                scenario.save(os.path.join(out_dir, "scenario.yaml"))
                self._metrics = LineFile(os.path.join(out_dir, "metrics.jsonl"))
            except OSError as exc:          # a set-up error: the node exits 2 with this line
                raise ValueError(f"output_dir {out_dir}: {exc.strerror or exc}"
                                 f"{'' if isinstance(exc, WriteFailure) else f' ({exc.filename})'}") from None

    def record(self, rec):
        self._append(self._metrics, rec)

    def sets(self, row):
        if self.out_dir and self._sets is None:
            self._sets = LineFile(os.path.join(self.out_dir, "sets.jsonl"))
        self._append(self._sets, row)

    def _append(self, lines, obj):
        """One line, unless a write failed before (then nothing more is written)."""
        if lines is None or self.failure:
            return
        try:
            lines.append(obj)
        except WriteFailure as exc:
            self.failure = str(exc)

    def finish(self, summary):
        """Write summary.json (into its reserved space) and close the files. After
        a write failure the summary is ``aborted``, with the failure as its reason."""
        for f in (self._metrics, self._sets):
            if f:
                f.close()
        self._metrics = self._sets = None
        if self.failure:
            summary = outcome(dict(summary, reason=self.failure), "aborted")
        if self._summary:
            self._summary.write_json(summary)
            self._summary = None
        return summary
