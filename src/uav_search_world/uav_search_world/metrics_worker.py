"""The world's per-step measurement, off the relay's critical path (ROS-free).

The estimates the relay carried at step k are decoded, and the Fig. 5 metrics
and the invariant on ground truth computed, by ``measure`` (in the world node:
a child process, child_process.Child, so that the relay keeps its GIL), fed by
one thread (FIFO, so records stay in step order). Each step is *held* until
the estimates of step k + 1 are relayed, then released, so that it does not
compete with the relay. Every record is written to disk (ResultsWriter) and
handed to ``publish`` as soon as it is computed.
"""
from concurrent.futures import ThreadPoolExecutor, wait
import threading
from typing import NamedTuple

from uav_search_agent.model.uav_model import EstimatorParams
from uav_search_agent.protocol.message_bounds import MessageBounds

from .results import sets_row
from .truth import certify_threshold, step_metrics


class MetricsSetup(NamedTuple):
    """What the metrics process (ros/metrics_child.py) is started with."""
    scenario: object
    period: float
    estimator: EstimatorParams
    cone_count: int
    bounds: MessageBounds


def measure_step(k, period, decoded, scenario, caches, states, with_sets):
    """(record, sets row or None) of step k from the decoded estimates {uav: Estimate};
    (None, None) when none decoded. ``caches``: kept by the caller between steps."""
    if not decoded:
        return None, None
    ids = sorted(decoded)
    rec = step_metrics(k, period, [decoded[i] for i in ids], ids, scenario.targets, True,
                       [caches.setdefault(i, {}) for i in ids], states, certify_threshold(scenario.params))
    return rec, sets_row(k, decoded) if with_sets else None


class MetricsWorker:
    def __init__(self, steps, writer, measure, publish, reject, sets_steps=(-1,), fleet=()):
        """measure((k, messages, states, with_sets)) -> (record, sets row, [(uav, reason)]
        rejected, [uav] unmeasured: no whole state to measure); publish(record);
        reject(uav, reason). ``fleet``: the UAV ids a certificate needs (every one measured);
        ``certified_step`` is the first step whose record (truth.step_metrics, the
        certificate the in-process runner's stop_when_certified reads) is certified."""
        self.steps, self.writer, self.measure = steps, writer, measure
        self.publish, self.reject = publish, reject
        self.sets_steps, self.fleet = tuple(sets_steps), set(fleet)
        self.records, self.errors = [], []
        self.unmeasured = 0               # UAV-steps left out: no whole state of that UAV
        self.flown = []                   # every step held: flown, to be measured
        self.certified_step = None        # the first step certified with every UAV measured
        self._pool = ThreadPoolExecutor(max_workers=1)
        self._held, self._futures = None, []
        self._lock, self._closed = threading.Lock(), False

    def hold(self, k, messages, states):
        """Step k's relayed estimates {uav: message} and true states, released later."""
        self.release()
        self._held = (k, dict(messages), dict(states))
        self.flown.append(k)

    def release(self):
        if self._held is not None:
            self._futures.append(self._pool.submit(self._measure, *self._held))
            self._held = None

    def settle(self, timeout=None):
        """Measure what is held now and wait for every record so far (at most ``timeout`` s)."""
        self.release()
        wait(self._futures, timeout)

    def close(self, timeout=None):
        """Measure what is held, wait for the records (at most ``timeout`` s); return
        them. A step whose measurement raised is in ``errors`` (the mission is then
        not a success); one not measured by then is left out (``unmeasured_steps``)."""
        self.release()
        done, pending = wait(self._futures, timeout)
        with self._lock:
            self._closed = True           # an answer after the deadline is not taken
        for f in pending:
            f.cancel()
        self._pool.shutdown(wait=False, cancel_futures=True)
        self.errors = [f"{type(f.exception()).__name__}: {f.exception()}" for f in done if f.exception()]
        return self.records

    def unmeasured_steps(self):
        """The steps flown but without a record, in order."""
        measured = {r["step"] for r in self.records}
        return [k for k in self.flown if k not in measured]

    def _measure(self, k, messages, states):
        with_sets = k in self.sets_steps or (-1 in self.sets_steps and k == self.steps - 1)
        rec, row, rejected, unmeasured = self.measure((k, messages, states, with_sets))
        with self._lock:
            if self._closed:
                return
            for i, reason in rejected:
                self.reject(i, reason)
            self.unmeasured += len(unmeasured)
            if rec is None:
                return
            self.records.append(rec)
            whole = set(messages) - {i for i, _ in rejected} - set(unmeasured) >= self.fleet
            if whole and rec["certified"] and self.certified_step is None:
                self.certified_step = k
            self.writer.record(rec)
            if row is not None:
                self.writer.sets(row)
        self.publish(rec)
