"""The world's per-step measurement, off the relay's critical path (ROS-free).

The estimates the relay carried at step k are decoded, and the Fig. 5 metrics
and the invariant on ground truth computed, on one worker thread (FIFO, so
records stay in step order). Each step is *held* until the estimates of step
k + 1 are relayed, then released to the worker, so that it does not compete
with the relay. Every record is written to disk (ResultsWriter) and handed to
``publish`` as soon as it is computed.
"""
from concurrent.futures import ThreadPoolExecutor

from .results import sets_row
from .truth import step_metrics


class MetricsWorker:
    def __init__(self, scenario, period, steps, writer, decode, publish, sets_steps=(-1,)):
        """decode(uav, message) -> Estimate or None (rejected); publish(record)."""
        self.scenario, self.period, self.steps = scenario, period, steps
        self.writer, self.decode, self.publish = writer, decode, publish
        self.sets_steps = tuple(sets_steps)
        self.records, self.caches, self.errors = [], {}, []
        self._pool = ThreadPoolExecutor(max_workers=1)
        self._held, self._futures = None, []

    def hold(self, k, messages, states):
        """Step k's relayed estimates {uav: message} and true states, released later."""
        self.release()
        self._held = (k, dict(messages), dict(states))

    def release(self):
        if self._held is not None:
            self._futures.append(self._pool.submit(self._measure, *self._held))
            self._held = None

    def close(self):
        """Measure what is held, wait for every record; return them. A step whose
        measurement raised is in ``errors`` (the mission is then not a success)."""
        self.release()
        self._pool.shutdown(wait=True)
        self.errors = [f"{type(f.exception()).__name__}: {f.exception()}" for f in self._futures if f.exception()]
        return self.records

    def _measure(self, k, messages, states):
        decoded = {i: e for i, e in ((i, self.decode(i, m)) for i, m in sorted(messages.items())) if e is not None}
        if not decoded:
            return
        ids = sorted(decoded)
        rec = step_metrics(k, self.period, [decoded[i] for i in ids], ids, self.scenario.targets, True,
                           [self.caches.setdefault(i, {}) for i in ids], states)
        self.records.append(rec)
        self.writer.record(rec)
        if k in self.sets_steps or (-1 in self.sets_steps and k == self.steps - 1):
            self.writer.sets(sets_row(k, decoded))
        self.publish(rec)
