"""What the world accepts from UAV i during step k, ROS-free (docs/messages.md).

A message reaches these checks once it came on UAV i's own topics, within the
size bound and signed by i's key (the node checks that). It is then accepted when

- it names UAV i: a UAV speaks only for itself;
- the mission is under way (step 0 began, the mission did not finish) and it
  is for the current step k. An estimate (or a record) may also be *late*, for an earlier
  step: it is still relayed (fusing an older estimate is sound, eq. 6) but no
  longer counts for step k, nor is it measured;
- and, for a control or a plan, its content is within bounds (the node
  decodes it: ros.messages).

The node admits on each of UAV i's topics only steps newer than the last it
took (protocol/admission.py, the MAVLink 2 rule: one in-order publisher per
topic), so a replay or a second message for a step never reaches these checks.
Here, duplicates are not refused: a second control of UAV i for step k replaces
the first (the UAV's latest word), and an estimate or plan is relayed as often
as it is accepted.
"""

KINDS = ("control", "estimate", "plan", "record")     # record: with estimator.byzantine_tolerance >= 1


class StepInputs:
    """The current step's inputs: each UAV's control u_{i,k} and its estimate
    for step k (the serialized bytes the relay carried, measured later)."""

    def __init__(self, ids):
        self.ids = sorted(ids)
        self.step = 0
        self.open = False                 # step 0 began and the mission is not finished
        self.controls, self.estimates = {}, {}

    def begin(self, step):
        self.step, self.open = step, True
        self.controls, self.estimates = {}, {}

    def close(self, step):
        """The mission finished at ``step``: nothing is accepted any more."""
        self.step, self.open = step, False

    def refusal(self, kind, uav, step, claimed):
        """Why UAV ``uav``'s ``kind`` for ``step``, naming UAV ``claimed``, is refused; None if it is not."""
        if kind not in KINDS:
            raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
        if claimed != uav:
            return f"on /uav{uav}/ topics but names UAV {claimed}"
        late_ok = kind in ("estimate", "record") and step < self.step
        if not self.open or step > self.step or (step < self.step and not late_ok):
            return f"UAV {uav} {kind} for step {step}, world at step {self.step}"
        return None

    def is_late(self, step):
        """An accepted message for an earlier step (an estimate only)."""
        return step < self.step

    def control(self, uav, u):
        """UAV ``uav``'s accepted control; True once every UAV's is in."""
        self.controls[uav] = u
        return len(self.controls) == len(self.ids)

    def estimate(self, uav, raw):
        """UAV ``uav``'s accepted estimate for the current step; True once every UAV's is in."""
        self.estimates[uav] = raw
        return len(self.estimates) == len(self.ids)
