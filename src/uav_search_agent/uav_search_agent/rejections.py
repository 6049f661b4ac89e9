"""Rejected messages, counted per kind and reason, logged without flooding (ROS-free).

A rejection's reason names numbers (steps, ids, sizes); its *category* is the
reason with the numbers taken out, so that "estimate for step 7, current step 9"
and "... step 8, ... step 10" count as one reason. The first rejection of each
category is logged at once; after that at most one line per kind every
``interval`` seconds, saying how many were rejected since.
"""
import re
import time
from collections import Counter

_NUMBER = re.compile(r"-?\d+(\.\d+)?([eE][-+]?\d+)?")


def category(reason):
    return _NUMBER.sub("#", reason)


class RejectionLog:
    def __init__(self, log, interval=5.0, clock=time.monotonic):
        """``log(line)``: where a line goes (a node's warning logger)."""
        self.log, self.interval, self.clock = log, interval, clock
        self.counts = Counter()            # (kind, category) -> count
        self._last = {}                    # kind -> time of its last line
        self._quiet = Counter()            # kind -> rejections not logged since
        self.last = None                   # (kind, reason) of the latest rejection

    def reject(self, kind, reason):
        self.last = (kind, reason)
        key = (kind, category(reason))
        first = key not in self.counts
        self.counts[key] += 1
        now = self.clock()
        if first or now - self._last.get(kind, -1e18) >= self.interval:
            more = self._quiet.pop(kind, 0)
            self.log(f"rejected {kind}: {reason}" + (f" (and {more} more {kind} rejections since)" if more else ""))
            self._last[kind] = now
        else:
            self._quiet[kind] += 1

    def by_kind(self):
        out = Counter()
        for (kind, _), n in self.counts.items():
            out[kind] += n
        return dict(out)

    def summary(self):
        """{kind: {category: count}}, for summary.json."""
        out = {}
        for (kind, cat), n in sorted(self.counts.items()):
            out.setdefault(kind, {})[cat] = n
        return out
