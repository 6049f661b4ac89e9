"""Start ROS executables as OS processes and stop them cleanly (ROS-free)."""
import ctypes
import itertools
import os
import signal
import subprocess
import time

from ament_index_python.packages import get_package_prefix
import domain_coordinator


def executable(package, name):
    """lib/<package>/<name> resolved through the ament index, as ``ros2 run`` does."""
    path = os.path.join(get_package_prefix(package), "lib", package, name)
    if not os.access(path, os.X_OK):
        raise FileNotFoundError(f"no executable {name!r} in package {package!r} ({path})")
    return path


def domain_range(text=None):
    """The ROS_DOMAIN_IDs uav-search may take: ``UAVS_DOMAIN_IDS`` ("lo-hi", within
    1-100, e.g. to leave some to other users of the machine), else 1-100."""
    text = text if text is not None else os.environ.get("UAVS_DOMAIN_IDS", "1-100")
    try:
        lo, hi = (int(v) for v in text.split("-"))
    except ValueError:
        raise ValueError(f"UAVS_DOMAIN_IDS must be 'lo-hi', got {text!r}") from None
    if not 1 <= lo <= hi <= 100:
        raise ValueError(f"UAVS_DOMAIN_IDS must lie within 1-100, got {text!r}")
    return range(lo, hi + 1)


class DomainLock:
    """Holds a ROS_DOMAIN_ID no other run on this machine holds, through
    domain_coordinator (a port bound per domain), until ``release()``."""

    def __init__(self, wanted=None):
        ids = domain_range()
        tries = itertools.count(os.getpid())      # spread concurrent runs over the range
        self._reservation = domain_coordinator.domain_id(
            lambda: wanted if wanted is not None else ids[next(tries) % len(ids)])
        try:
            self.domain = self._reservation.__enter__()
        except RuntimeError:
            raise RuntimeError("no free ROS_DOMAIN_ID" if wanted is None else f"ROS_DOMAIN_ID {wanted} is in use")

    def release(self):
        self._reservation.__exit__(None, None, None)


class ThisHost:
    """Where a ProcessGroup starts its processes: here, on this machine's network.
    Another placement (netns.py: one network namespace per process) gives each
    process name its command line, the environment to add and a function that
    moves the child there before it runs (None: stay)."""

    def argv(self, name, argv):
        return argv

    def env(self, name):
        return {}

    def enter(self, name):
        return None

    def close(self):
        pass


class ProcessGroup:
    """Child processes, each in its own session so that nothing is left behind,
    each started where ``placement`` (default ThisHost) puts it."""

    def __init__(self, env, placement=None):
        self.env, self.procs, self.argv = env, {}, {}
        self.placement = placement or ThisHost()

    def start(self, name, argv, log_path=None, append=False):
        out = open(log_path, "a" if append else "w") if log_path else subprocess.DEVNULL
        self.argv[name] = argv
        place = self.placement
        self.procs[name] = subprocess.Popen(place.argv(name, argv), env=dict(self.env, **place.env(name)), stdout=out,
                                            stderr=subprocess.STDOUT, start_new_session=True,
                                            preexec_fn=_child_setup(place.enter(name)))
        return self.procs[name]

    def restart(self, name, log_path=None):
        """Start ``name`` again with the same command line, its log appended to."""
        return self.start(name, self.argv[name], log_path, append=True)

    def first_exit(self, poll=0.1, ignore=(), on_poll=None):
        """Block until a child (not in ``ignore``) exits; return (name, returncode).
        ``on_poll()`` is called every ``poll`` seconds meanwhile (progress)."""
        while True:
            for name, p in self.procs.items():
                if name not in ignore and p.poll() is not None:
                    return name, p.returncode
            if on_poll:
                on_poll()
            time.sleep(poll)

    def wait(self, name, timeout):
        """Return code of child ``name`` once it exits, or None after ``timeout`` s."""
        try:
            return self.procs[name].wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            return None

    def stop(self, grace=5.0):
        """SIGINT every child's session, then SIGKILL what is still alive."""
        for p in self.procs.values():
            if p.poll() is None:
                _signal_group(p, signal.SIGINT)
        deadline = time.monotonic() + grace
        for p in self.procs.values():
            try:
                p.wait(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                _signal_group(p, signal.SIGKILL)
                p.wait()


def _child_setup(enter):
    """The preexec_fn of a child: die with the launcher, then ``enter()`` its place (if any)."""
    if enter is None:
        return _die_with_parent
    return lambda: (_die_with_parent(), enter())


def _die_with_parent():
    """In the child: receive SIGTERM when the launcher dies, even by SIGKILL (Linux)."""
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGTERM)        # PR_SET_PDEATHSIG
    except OSError:
        pass


def _signal_group(p, sig):
    try:
        os.killpg(p.pid, sig)
    except ProcessLookupError:
        pass
