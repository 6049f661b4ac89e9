"""One Linux network namespace per process of a mission, joined by veth links to a bridge (ROS-free).

Each namespace is held by a small holder process (``python -m uav_search_tools.hosts``):
it lives exactly as long as its stdin pipe from the launcher is open, and gets
SIGTERM when the launcher dies (PR_SET_PDEATHSIG), so a namespace disappears with
the launcher and the nodes in it, even after a SIGKILL; the veth links and the
bridge (in a namespace of its own, the "hub") go with their namespaces. Nothing is
created in the machine's own namespace, and nothing is named (no ``ip netns add``):
no clean-up is ever needed. Needs CAP_SYS_ADMIN and CAP_NET_ADMIN (root) and
``ip`` (iproute2); ``tc`` for the optional link model (netem).
"""
import ctypes
import ipaddress
import os
import signal
import subprocess
import sys

CLONE_NEWNET = 0x40000000
PR_SET_PDEATHSIG = 1
HOST_INTERFACE = "eth0"
BRIDGE = "br0"


class NamespacesUnavailable(RuntimeError):
    """This machine (or user) cannot create network namespaces or links."""


def _libc():
    return ctypes.CDLL("libc.so.6", use_errno=True)


def _check(rc, what):
    if rc != 0:
        err = ctypes.get_errno()
        raise OSError(err, f"{what}: {os.strerror(err)}")


def enter_namespace(pid):
    """Move the calling process into the network namespace of process ``pid`` (setns(2))."""
    fd = os.open(f"/proc/{pid}/ns/net", os.O_RDONLY)
    try:
        _check(_libc().setns(fd, CLONE_NEWNET), f"setns into the network namespace of {pid}")
    finally:
        os.close(fd)


def namespace_id(pid):
    """The kernel's name of the network namespace of ``pid``, e.g. ``net:[4026532301]``."""
    return os.readlink(f"/proc/{pid}/ns/net")


def hold():
    """The holder: unshare(CLONE_NEWNET), say ``ready <namespace>`` on stdout, then
    live until stdin closes (the launcher exited) or SIGTERM (the launcher died)."""
    parent = os.getppid()
    libc = _libc()
    try:
        _check(libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM), "prctl(PR_SET_PDEATHSIG)")
        _check(libc.unshare(CLONE_NEWNET), "unshare(CLONE_NEWNET)")
    except OSError as e:
        print(e, file=sys.stderr, flush=True)
        return 1
    if os.getppid() != parent:          # the launcher died before PDEATHSIG was armed
        return 1
    print("ready", namespace_id(os.getpid()), flush=True)
    sys.stdin.buffer.read()
    return 0


class Holder:
    """A process holding a new network namespace open."""

    def __init__(self):
        package_root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
        path = os.pathsep.join(p for p in (package_root, os.environ.get("PYTHONPATH")) if p)
        self.proc = subprocess.Popen([sys.executable, "-m", "uav_search_tools.hosts"], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                     start_new_session=True, env=dict(os.environ, PYTHONPATH=path))
        line = self.proc.stdout.readline().split()
        if line[:1] != ["ready"]:
            self.proc.wait()
            raise NamespacesUnavailable(self.proc.stderr.read().strip() or f"holder exited {self.proc.returncode}")
        self.pid, self.namespace = self.proc.pid, line[1]

    def run(self, argv, stdin=None):
        """Run ``argv`` inside this namespace; NamespacesUnavailable with its error text if it fails."""
        r = subprocess.run(argv, input=stdin, capture_output=True, text=True,
                           preexec_fn=lambda: enter_namespace(self.pid))
        if r.returncode != 0:
            raise NamespacesUnavailable(f"{' '.join(argv)}: {(r.stderr or r.stdout).strip()}")
        return r.stdout

    def ip(self, *commands):
        """``ip -batch`` of these commands, inside this namespace."""
        return self.run(["ip", "-batch", "-"], "\n".join(commands) + "\n")

    def close(self):
        if self.proc.poll() is None:
            self.proc.stdin.close()
            self.proc.wait()


class Network:
    """A LAN of hosts, one namespace per name, each with ``eth0`` at an address of
    ``subnet`` (the bridge is in a namespace of its own). ``netem``: tc netem
    arguments for every host's egress (e.g. ``["delay", "20ms", "loss", "1%"]``)."""

    def __init__(self, names, subnet="10.77.0.0/24", netem=()):
        addresses = ipaddress.ip_network(subnet).hosts()
        self.hub, self.hosts, self.addresses = None, {}, {}
        try:
            self.hub = Holder()
            self.hub.ip(f"link add {BRIDGE} type bridge", f"link set {BRIDGE} up")
            for k, name in enumerate(names):
                self.addresses[name] = str(next(addresses))
                self.hosts[name] = self._host(f"v{k}", self.addresses[name], subnet, netem)
        except BaseException:
            self.close()
            raise

    def _host(self, link, address, subnet, netem):
        host = Holder()
        self.hub.ip(f"link add {link} type veth peer name {HOST_INTERFACE} netns {host.pid}",
                    f"link set {link} master {BRIDGE}", f"link set {link} up")
        prefix = ipaddress.ip_network(subnet).prefixlen
        host.ip("link set lo up", f"addr add {address}/{prefix} dev {HOST_INTERFACE}", f"link set {HOST_INTERFACE} up")
        if netem:
            host.run(["tc", "qdisc", "add", "dev", HOST_INTERFACE, "root", "netem", *netem])
        return host

    def enter(self, name):
        """A function that moves the calling process into host ``name`` (a preexec_fn)."""
        pid = self.hosts[name].pid
        return lambda: enter_namespace(pid)

    def describe(self):
        """{name: {address, interface, namespace}} and the hub's namespace."""
        hosts = {n: {"address": self.addresses[n], "interface": HOST_INTERFACE, "namespace": h.namespace}
                 for n, h in self.hosts.items()}
        return {"hub": self.hub.namespace, "hosts": hosts}

    def close(self):
        for holder in [*self.hosts.values(), self.hub]:
            if holder is not None:
                holder.close()


if __name__ == "__main__":
    sys.exit(hold())
