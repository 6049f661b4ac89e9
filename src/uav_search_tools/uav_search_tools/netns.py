"""``netns``: the mission of ``start`` with one host per process: the world and each
UAV in its own Linux network namespace, on a LAN (veth links to a bridge) that it
creates and that vanishes with its processes, even when the command is killed.

DDS runs over UDP only, between the hosts' own addresses: each node gets a Fast DDS
XML profile (<out>/dds/<name>.xml) with a UDPv4 transport only (no shared memory),
static unicast peers (the other hosts) and no multicast; <out>/hosts.json says which
host has which address and namespace. Each node gets a keystore with its own private
key only (<out>/hosts/<name>/keys, as ``keys export`` writes it). ``--netem`` adds a
link model to every host's egress (tc netem, e.g. ``--netem delay 20ms 5ms loss 1%``;
the kernel needs sch_netem). docs/deployment.md: the same on one computer per UAV.
Needs root (CAP_SYS_ADMIN, CAP_NET_ADMIN) and iproute2. Every option of ``start``
applies; exit codes as ``start``'s, and 2 if the hosts' network cannot be set up here.
"""
import ipaddress
import json
import os
import sys

from uav_search_agent.protocol.signing import export_keystore

from .dds_profile import fastdds_profile, profile_env
from .hosts import Network, NamespacesUnavailable
from .start import SetupError, build_parser, parse_args, run_mission


KEYSTORE_ARG = "keystore:="


def participant_id(name):
    """The keystore id of process ``name``: 0 for the world, i for uav<i>."""
    return 0 if name == "world" else int(name.removeprefix("uav"))


class NamespacedHosts:
    """The placement of a mission's processes on a Network: one host per name, each
    with the Fast DDS profile of its address and a keystore holding only its own
    private key, as on a computer of its own (a processes.ThisHost look-alike)."""

    def __init__(self, names, domain, out, subnet, netem):
        self.network = Network(names, subnet, netem)
        self.out, self.profiles = out, os.path.join(out, "dds")
        os.makedirs(self.profiles, exist_ok=True)
        addresses = self.network.addresses
        for name, address in addresses.items():
            peers = [a for n, a in addresses.items() if n != name]
            with open(self._profile(name), "w") as f:
                f.write(fastdds_profile(address, peers, domain))
        with open(os.path.join(out, "hosts.json"), "w") as f:
            json.dump(dict(self.network.describe(), domain=domain, subnet=subnet), f, indent=2)

    def _profile(self, name):
        return os.path.join(self.profiles, f"{name}.xml")

    def argv(self, name, argv):
        """``argv`` with the mission keystore replaced by an export of this host's share of it."""
        return [self._own_keystore(name, a[len(KEYSTORE_ARG):]) if a.startswith(KEYSTORE_ARG) else a for a in argv]

    def _own_keystore(self, name, mission_keys):
        own = os.path.join(self.out, "hosts", name, "keys")
        export_keystore(mission_keys, own, participant_id(name), force=True)
        return KEYSTORE_ARG + own

    def env(self, name):
        return profile_env(self._profile(name))

    def enter(self, name):
        return self.network.enter(name)

    def close(self):
        self.network.close()


def main(argv=None):
    ap = build_parser("netns", __doc__)
    ap.add_argument("--subnet", default="10.77.0.0/24", help="the hosts' IPv4 subnet (default 10.77.0.0/24)")
    ap.add_argument("--netem", nargs="+", default=[], metavar="ARG",
                    help="tc netem arguments for every host's link, e.g. delay 20ms 5ms loss 1%%")
    try:
        args = parse_args(sys.argv[1:] if argv is None else argv, ap)
    except SetupError as e:
        print(f"netns: {e}", file=sys.stderr)
        return 2
    try:
        hosts = ipaddress.IPv4Network(args.subnet).num_addresses - 2
    except ValueError as e:
        ap.error(f"--subnet: {e}")
    if hosts < args.uavs + 2:
        ap.error(f"--subnet {args.subnet} has room for {max(hosts, 0)} hosts, not {args.uavs + 2}")
    if args.out is None:
        args.out = os.path.join("results", f"netns-seed{args.seed}")
    try:
        return run_mission(args, lambda names, domain, out: NamespacedHosts(names, domain, out, args.subnet,
                                                                           args.netem))
    except NamespacesUnavailable as e:
        print(f"netns: cannot set up the hosts' network here: {e}", file=sys.stderr)
        return 2
    except SetupError as e:
        print(f"netns: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
