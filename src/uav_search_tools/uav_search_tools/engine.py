"""Seeded missions on Dask distributed: the one engine of ``montecarlo`` and ``campaign``.

The cluster is a ``LocalCluster`` of ``workers`` single-threaded worker
processes on this machine, or the running scheduler at ``scheduler``
(tcp://HOST:PORT: one started by dask-jobqueue on SLURM/PBS, by
dask-kubernetes, or by hand with ``dask scheduler`` and ``dask worker``; its
workers run the same installed project). A mission is a ``MissionSpec``; a
worker runs it into a private temporary directory and returns the files it
wrote, so workers need no filesystem shared with the client. The client alone
publishes a run, with one rename, into ``<out>/runs/<variant>/seed<NNN>/``
(the mission's files and cost.json: the worker that ran it, its CPU and wall time):
a published run is never redone (``pending``) nor published twice.

Failures: a run whose worker dies (killed, out of memory, its node lost) is
rescheduled by the scheduler on another worker; only that run is lost, up to
``distributed.scheduler.allowed-failures`` deaths (then it fails with
KilledWorker). A run that raises is retried ``RETRIES`` times, then reported as
failed and left unpublished (a rerun with the same arguments does it again).
Deterministic: a run depends only on its spec (the seed), never on the worker.
"""
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
import json
import logging
import os
import resource
import shutil
import socket
import sys
import tempfile
import time
import uuid

from .presets import DEFAULT as DEFAULT_PRESET, load_preset
from .progress import RunsProgress
from .runner import MissionParams, preset_scenario, run

COST = "cost.json"          # in each published run: the worker that ran it, its CPU and wall time
# A local cluster's housekeeping, made rare: the profiler (stack samples every 10 ms), the
# event-loop tick (20 ms) and the monitors take the GIL from the mission thread (+30% CPU per
# mission measured, docs/montecarlo.md). The same settings suit a remote cluster's workers.
LOCAL_WORKER_CONFIG = {"distributed.worker.profile.enabled": False, "distributed.admin.tick.interval": "1s",
                       "distributed.admin.system-monitor.interval": "5s",
                       "distributed.worker.memory.monitor-interval": "1s"}
RETRIES = 1                 # reruns of a mission that raised (a worker's death is the scheduler's)


@dataclass(frozen=True)
class MissionSpec:
    """One seeded mission: everything a worker needs (small and picklable).
    ``variant`` names its results directory runs/<variant>/seed<NNN>."""
    variant: str
    seed: int
    params: MissionParams
    preset: str = DEFAULT_PRESET
    uavs: int | None = None                 # the fleet size, if not the preset's
    sets_steps: frozenset = field(default_factory=frozenset)   # steps whose sets go to sets.jsonl

    @property
    def label(self):
        return f"{self.variant} seed {self.seed}"


@dataclass(frozen=True)
class RunResult:
    """What a worker sends back: the run's files (name -> bytes) and its cost."""
    spec: MissionSpec
    files: dict
    cpu_s: float                            # the mission's CPU time on its worker (its thread's)
    wall_s: float
    worker: str                             # host:pid that ran it


def run_dir(out, variant, seed):
    return os.path.join(out, "runs", variant, f"seed{seed:03d}")


def run_mission(spec):
    """On a worker: run ``spec`` into a private directory, return its files (RunResult)."""
    cpu0, wall0 = time.thread_time(), time.perf_counter()
    scenario = preset_scenario(load_preset(spec.preset), spec.seed, spec.uavs)
    with tempfile.TemporaryDirectory(prefix="uavs-run-") as tmp:
        run(scenario, spec.params, tmp, record_sets=bool(spec.sets_steps), sets_steps=spec.sets_steps or None)
        files = {}
        for name in sorted(os.listdir(tmp)):
            with open(os.path.join(tmp, name), "rb") as f:
                files[name] = f.read()
    return RunResult(spec, files, time.thread_time() - cpu0, time.perf_counter() - wall0,
                     f"{socket.gethostname()}:{os.getpid()}")


def publish(out, result):
    """Write a run's files beside its final directory, then rename them into place
    (one rename: a run directory is complete or absent). False if already published."""
    final = run_dir(out, result.spec.variant, result.spec.seed)
    if os.path.exists(os.path.join(final, "summary.json")):
        return False
    tmp = os.path.join(os.path.dirname(final), f".{os.path.basename(final)}.tmp{os.getpid()}")
    shutil.rmtree(tmp, ignore_errors=True)
    os.makedirs(tmp)
    cost = {"worker": result.worker, "cpu_s": round(result.cpu_s, 3), "wall_s": round(result.wall_s, 3)}
    for name, data in {**result.files, COST: (json.dumps(cost) + "\n").encode()}.items():
        with open(os.path.join(tmp, name), "wb") as f:
            f.write(data)
    shutil.rmtree(final, ignore_errors=True)      # a directory without summary.json is no run
    os.replace(tmp, final)
    return True


def pending(out, specs):
    """The specs not yet published under ``out``; removes what a killed client left half-written."""
    for variant in dict.fromkeys(s.variant for s in specs):
        parent = os.path.join(out, "runs", variant)
        os.makedirs(parent, exist_ok=True)
        for entry in os.listdir(parent):
            if entry.startswith("."):
                shutil.rmtree(os.path.join(parent, entry), ignore_errors=True)
    return [s for s in specs if not os.path.exists(os.path.join(run_dir(out, s.variant, s.seed), "summary.json"))]


@contextmanager
def cluster(workers=None, scheduler=None):
    """A dask.distributed Client: of the scheduler at ``scheduler`` if given, else
    of a LocalCluster with ``workers`` single-threaded worker processes."""
    from dask.distributed import Client, LocalCluster
    if scheduler:
        with Client(scheduler, timeout="30s") as client:
            yield client
        return
    import dask
    with dask.config.set(LOCAL_WORKER_CONFIG), \
            LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
                         dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR) as local, Client(local) as client:
        yield client


def run_all(client, out, specs, on_done=None):
    """Run ``specs`` on ``client``'s cluster, publishing each run as it finishes;
    ``on_done(result)`` after each. Returns (results, failures), failures as
    (spec, error text) of the runs that failed for good."""
    from dask.distributed import as_completed
    tag = uuid.uuid4().hex[:8]                    # keys unique on a shared scheduler
    futures = {client.submit(run_mission, s, key=f"mission-{s.variant}-seed{s.seed:03d}-{tag}",
                             retries=RETRIES, pure=False): s for s in specs}
    results, failures = [], []
    for future in as_completed(futures):
        if future.status != "finished":
            failures.append((futures[future], f"{type(future.exception()).__name__}: {future.exception()}"))
            continue
        result = future.result()
        future.release()
        publish(out, result)
        result = replace(result, files={})        # published: keep only the spec and the cost
        results.append(result)
        if on_done:
            on_done(result)
    return results, failures


def run_pending(tool, out, specs, workers=None, scheduler=None, what=""):
    """What ``montecarlo`` and ``campaign`` share: run the specs not yet published
    under ``out``, with a progress line and an ETA; says what it does and which runs
    failed (on stderr). Returns (runs done now, failures)."""
    todo = pending(out, specs)
    print(f"{tool}: {what}{len(specs)} runs ({len(todo)} to do, {len(specs) - len(todo)} done before) on "
          f"{scheduler or f'{workers} local worker(s)'}, results in {out}", flush=True)
    progress = RunsProgress(len(specs), len(specs) - len(todo))
    with cluster(workers, scheduler) as client:
        results, failures = run_all(client, out, todo, lambda r: progress.update(r.spec.label))
    progress.close()
    for s, error in failures:
        print(f"{tool}: {s.label} failed: {error}", file=sys.stderr)
    if failures:
        print(f"{tool}: {len(failures)} run(s) failed; rerun the same command to redo them", file=sys.stderr)
    return len(results), failures


def cpu_of_this_process():
    """CPU s of this process and its waited-for children (a LocalCluster's workers once closed)."""
    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def add_engine_arguments(ap):
    """--workers and --scheduler on an ArgumentParser."""
    ap.add_argument("--workers", "--jobs", type=int, default=os.cpu_count() or 1, dest="workers",
                    help="worker processes of the local Dask cluster (default: the cores)")
    ap.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                    help="run on the Dask cluster of this scheduler instead of a local one")
