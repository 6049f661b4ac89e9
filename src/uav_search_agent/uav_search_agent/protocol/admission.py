"""What a receiver drops before verifying or decoding a message, ROS-free.

A flood costs a receiver what it does per message; here that is a dict lookup
on the message's head (protocol/cdr_head.py: the UAV it names, its step and its
signature), and the rest is done only for what passes. Per link (the kind and
the UAV a message names, on one receiver) a message is dropped when

- its step is outside the window the receiver's step protocol admits
  (``lo``..``hi``, given by the caller: e.g. estimates up to bounds.late_steps
  behind, plans of the current step on);
- ``newer_only`` links (the world's inbound: one publisher, reliable, in order,
  one message per step), the MAVLink 2 rule: its step is not newer than the
  last verified one;
- it was verified before: same (kind, UAV, step, signature). Ed25519 is
  deterministic, so the signature is the digest of the signed bytes: a replay of
  a genuine message is dropped, and so is any other body carrying a signature
  already verified (it cannot verify: the scheme is strongly unforgeable). Of the
  kinds an honest sender sends once per step (ONE_PER_STEP), anything for a
  (kind, UAV, step) already taken is dropped, whatever its signature;
- the link has spent its budget, bounds.max_per_step signature checks in the
  receiver's current step, on a step the receiver does not await (late or far
  ahead). The steps it awaits, its current one and the next, are never cut: every
  candidate is verified until the genuine one is taken, so no forger, however
  fast, can push a genuine message of those steps out (a forgery with a valid
  head costs one signature check, about 0.1 ms). Genuine traffic needs one check
  per step (more only when a faulty link delivers delayed copies together: keep
  the budget above link.max_delay + 2).

Only messages verified and taken change what is remembered (``verified``), so
nothing unsigned, and nothing a content check refuses, can shut a link; memory
is bounded by the window.
"""
from collections import Counter

ONE_PER_STEP = ("estimate", "plan", "control", "observation", "record")     # an honest sender's kinds, one per step


class Admission:
    def __init__(self, max_per_step, newer_only=False):
        self.max_per_step, self.newer_only = int(max_per_step), newer_only
        self.step = None                    # the receiver's step the budgets count in
        self.checks = Counter()             # (kind, uav) -> signature checks this step
        self.last = {}                      # (kind, uav) -> step of the last verified message
        self.seen = {}                      # (kind, uav, step, signature) -> step, verified, in the window
        self.dropped = Counter()            # reason category -> messages dropped here

    def begin(self, step, oldest):
        """The receiver is at ``step``: fresh budgets; forget what is older than ``oldest``."""
        if step == self.step:
            return
        self.step, self.checks = step, Counter()
        if self.seen:
            self.seen = {key: s for key, s in self.seen.items() if s >= oldest}

    def refusal(self, kind, head, lo, hi):
        """Why ``head`` (a cdr_head.Head of ``kind``) is dropped unverified, or None (then
        it spends one check of its link's budget)."""
        link = (kind, head.uav)
        if not lo <= head.step <= hi:
            return self._drop("outside", f"{kind} of UAV {head.uav} for step {head.step}, outside {lo}..{hi}")
        if self.newer_only and head.step <= self.last.get(link, -1):
            return self._drop("old", f"{kind} of UAV {head.uav} for step {head.step}, not newer than the last "
                                     f"verified ({self.last[link]})")
        if (kind, head.uav, head.step, head.signature) in self.seen or (kind, head.uav, head.step) in self.seen:
            return self._drop("duplicate", f"{kind} of UAV {head.uav} for step {head.step}, already verified "
                                           "(a replay or a duplicate)")
        awaited = self.step is not None and head.step in (self.step, self.step + 1)
        if not awaited and self.checks[link] >= self.max_per_step:
            return self._drop("budget", f"{kind} of UAV {head.uav}: over bounds.max_per_step "
                                        f"{self.max_per_step} signature checks this step")
        self.checks[link] += 1
        return None

    def verified(self, kind, head):
        """``head``'s signature verified and its message taken: remember it."""
        link = (kind, head.uav)
        self.last[link] = max(head.step, self.last.get(link, -1))
        if not self.newer_only:
            self.seen[(kind, head.uav, head.step, head.signature)] = head.step
            if kind in ONE_PER_STEP:
                self.seen[(kind, head.uav, head.step)] = head.step

    def _drop(self, category, reason):
        self.dropped[category] += 1
        return reason
