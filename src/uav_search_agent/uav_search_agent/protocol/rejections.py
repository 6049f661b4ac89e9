"""Rejected messages, counted per kind and reason, logged without flooding (ROS-free).

A rejection's reason names numbers (steps, ids, sizes); its *category* is the
reason with the numbers taken out, so that "estimate for step 7, current step 9"
and "... step 8, ... step 10" count as one reason. Rejections are counted per
kind, category and sender (when the sender is known: it is proven by a valid
signature, or named by the topic). The first rejection of each category is
logged at once; after that at most one line per kind and sender every
``interval`` seconds, saying how many were rejected since.
"""
import re
import threading
import time
from collections import Counter

_NUMBER = re.compile(r"-?\d+(\.\d+)?([eE][-+]?\d+)?")


def category(reason):
    return _NUMBER.sub("#", reason)


_CACHED = 4096                          # reasons whose category is remembered (a flood repeats a few)


class RejectionLog:
    def __init__(self, log, interval=5.0, clock=time.monotonic):
        """``log(line)``: where a line goes (a node's warning logger)."""
        self.log, self.interval, self.clock = log, interval, clock
        self.counts = Counter()            # (kind, category, sender) -> count
        self._seen = set()                 # (kind, category) logged once already: O(1) per rejection under a flood
        self._categories = {}              # reason -> category(reason), at most _CACHED
        self._last = {}                    # (kind, sender) -> time of its last line
        self._quiet = Counter()            # (kind, sender) -> rejections not logged since
        self.last = None                   # (kind, reason) of the latest rejection
        self._lock = threading.Lock()      # the world rejects from its metrics thread too

    def reject(self, kind, reason, sender=None):
        with self._lock:
            self._reject(kind, reason, sender)

    def _reject(self, kind, reason, sender):
        self.last = (kind, reason)
        cat = self._categories.get(reason)
        if cat is None:
            if len(self._categories) >= _CACHED:
                self._categories.clear()
            cat = self._categories[reason] = category(reason)
        first = (kind, cat) not in self._seen
        self._seen.add((kind, cat))
        self.counts[(kind, cat, sender)] += 1
        now, who = self.clock(), (kind, sender)
        if first or now - self._last.get(who, -1e18) >= self.interval:
            more = self._quiet.pop(who, 0)
            self.log(f"rejected {kind}: {reason}" + (f" (and {more} more {kind} rejections since)" if more else ""))
            self._last[who] = now
        else:
            self._quiet[who] += 1

    def summary(self):
        """{kind: {category: count}} and, where senders are known, {"by_sender": {kind: {sender: count}}}."""
        out, by_sender = {}, {}
        for (kind, cat, sender), n in sorted(list(self.counts.items()),
                                             key=lambda kv: (kv[0][0], kv[0][1], str(kv[0][2]))):
            out.setdefault(kind, {})
            out[kind][cat] = out[kind].get(cat, 0) + n
            if sender is not None:
                per = by_sender.setdefault(kind, {})
                per[str(sender)] = per.get(str(sender), 0) + n
        if by_sender:
            out["by_sender"] = by_sender
        return out
