"""A function served by a child Python process, ROS-free.

The world's metrics run in one, beside its relay, rather than on a thread of
the world that would hold its GIL while the relay waits. The child runs
``python -m <module> <fd>``: it reads its set-up, then one job at a time, over
a socketpair (multiprocessing.connection: pickled, framed), and answers each
with ("ok", result) or ("error", text). It runs in its own session, so a
Ctrl-C at the terminal reaches only its parent, which ends it by closing the
socket (the child sees EOF; also when its parent dies), and at a lower
priority (``NICE``): what it computes is off the step's critical path.
"""
import os
import socket
import subprocess
import sys
from multiprocessing.connection import Connection

NICE = 10


class ChildError(RuntimeError):
    """The child failed a job, or is gone; str() says which and why."""


class Child:
    def __init__(self, module, setup):
        mine, theirs = socket.socketpair()
        self.proc = subprocess.Popen([sys.executable, "-m", module, str(theirs.fileno())],
                                     pass_fds=(theirs.fileno(),), start_new_session=True)
        theirs.close()
        self.conn = Connection(mine.detach())
        self.module = module
        self.conn.send(setup)

    def call(self, job):
        """The child's answer to ``job``; raises ChildError."""
        try:
            self.conn.send(job)
            status, value = self.conn.recv()
        except (EOFError, OSError) as exc:
            raise ChildError(f"{self.module} process ended (exit code {self.proc.poll()}): {exc!r}") from None
        if status != "ok":
            raise ChildError(value)
        return value

    def close(self, timeout=5.0):
        self.conn.close()
        try:
            self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()


def serve(make_handler):
    """The child's main loop: ``make_handler(setup)`` gives ``handle(job) -> result``."""
    os.nice(NICE)
    conn = Connection(int(sys.argv[1]))
    try:
        handle = make_handler(conn.recv())
    except EOFError:
        return 0
    while True:
        try:
            job = conn.recv()
        except (EOFError, OSError):
            return 0
        try:
            answer = ("ok", handle(job))
        except Exception as exc:  # reported to the parent, which records it as a metrics error
            answer = ("error", f"{type(exc).__name__}: {exc}")
        try:
            conn.send(answer)
        except OSError:
            return 0
