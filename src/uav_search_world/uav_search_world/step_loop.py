"""The world's step loop, ROS-free: when step k ends, in lockstep and realtime.

Per step the world waits for three things from every UAV: its estimate, its
plan and its control (the relay needs the first two, the dynamics the third).

- ``lockstep``: step k ends once every awaited UAV has sent all three, or
  ``control_timeout`` seconds after it began. A UAV whose control is still
  missing then is declared *lost-link*: from the next step on it is no longer
  waited for (the world flies it by the lost-link rule, its last input held,
  see World.advance), so a crashed agent costs one timeout, not one per step.
  It is awaited again as soon as anything of it arrives for a current step.
- ``realtime``: step k ends every period T of wall time (the caller polls on
  a timer); a missing control is counted and the last input held.
- In both modes step 0 waits for every UAV (start-up: publishers still
  matching), until ``start_timeout``.

The caller reports arrivals (``arrive``) and polls (``poll``) with the time;
``poll`` says what to do and the loop keeps the counts for the summary.
"""
from collections import Counter
from dataclasses import dataclass, field

MODES = ("lockstep", "realtime")
KINDS = ("estimate", "plan", "control")


@dataclass
class StepEnd:
    """How a step ended: the UAVs that were late (anything missing), those whose
    control was missing (their last input is held), and those newly lost-link."""
    step: int
    late: list = field(default_factory=list)
    missed_controls: list = field(default_factory=list)
    newly_lost: list = field(default_factory=list)
    timed_out: bool = False


class StepLoop:
    def __init__(self, ids, mode, control_timeout, start_timeout, now):
        if mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
        self.ids, self.mode = sorted(ids), mode
        self.control_timeout, self.start_timeout = float(control_timeout), float(start_timeout)
        self.t_created = now
        self.started = False
        self.step = 0
        self.deadline = None
        self.arrived = {kind: set() for kind in KINDS}
        self.lost = set()
        self.missed_controls = 0          # controls the world had to replace, every mode
        self.missed_by_uav = Counter()
        self.lost_steps = Counter()       # steps each UAV was lost-link (not waited for)
        self.timeouts = 0                 # lockstep steps that ended on control_timeout

    def begin(self, step, now):
        """Step ``step`` begins (its observations are out)."""
        self.started, self.step = True, step
        self.arrived = {kind: set() for kind in KINDS}
        self.deadline = now + self.control_timeout

    def arrive(self, kind, uav):
        """UAV ``uav``'s ``kind`` for the current step arrived (validated by the caller);
        True if the UAV was lost-link: it is back, awaited again from now on."""
        self.arrived[kind].add(uav)
        back = uav in self.lost
        self.lost.discard(uav)
        return back

    def awaited(self):
        """The UAVs this step waits for: all at step 0, else all but the lost-link."""
        return self.ids if self.step == 0 else [i for i in self.ids if i not in self.lost]

    def late(self):
        return [i for i in self.awaited() if any(i not in self.arrived[k] for k in KINDS)]

    def poll_start(self, now, agents_ready):
        """Before step 0: "start" once the agents are ready, "abort" after
        start_timeout, else None."""
        if agents_ready:
            return "start"
        return "abort" if now - self.t_created > self.start_timeout else None

    def poll(self, now, period_elapsed=False):
        """During a step: a StepEnd if the step is over, else None.
        ``period_elapsed``: realtime only, the caller's timer fired."""
        late = self.late()
        if not late:
            return self._end(timed_out=False)
        if self.mode == "realtime" and period_elapsed and self.step > 0:
            return self._end(timed_out=False)
        if now > self.deadline:
            return self._end(timed_out=True)
        return None

    def _end(self, timed_out):
        missed = [i for i in self.ids if i not in self.arrived["control"]]
        end = StepEnd(self.step, late=self.late(), missed_controls=missed, timed_out=timed_out)
        self.missed_controls += len(missed)
        self.missed_by_uav.update(missed)
        self.lost_steps.update(self.lost)
        if timed_out and self.mode == "lockstep":
            self.timeouts += 1
        if timed_out and self.step > 0:
            end.newly_lost = [i for i in missed if i not in self.lost]
            self.lost |= set(missed)
        return end
