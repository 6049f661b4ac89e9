"""One host per process (``netns``): the world and each UAV in its own network
namespace, DDS over UDP between the hosts' addresses only, gives the same per-step
metrics as the in-process runner; a killed launcher leaves no namespace behind.
Skipped (with the error) where network namespaces cannot be created."""
import json
import os
import signal
import socket
import subprocess
import sys
import time
import xml.etree.ElementTree as ET

import pytest

from test_launcher import KEYS, _alive, _interrupted_results, _wait_for_step, _wait_gone, read_jsonl
from test_ros_run import resolve
from uav_search_tools.dds_profile import fastdds_profile, port, DISCOVERY_UNICAST, USER_UNICAST
from uav_search_tools.hosts import Network, NamespacesUnavailable

NS = "{http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles}"


@pytest.fixture(scope="module")
def namespaces():
    """Skip unless this machine lets us create namespaces, veth links and a bridge."""
    try:
        Network(["probe"]).close()
    except (NamespacesUnavailable, OSError) as e:
        pytest.skip(f"network namespaces unavailable here: {e}")


def test_the_profile_has_udp_only_and_the_other_hosts_as_peers():
    root = ET.fromstring(fastdds_profile("10.1.0.2", ["10.1.0.1", "10.1.0.3"], domain=7))
    rtps = root.find(f"{NS}profiles/{NS}participant/{NS}rtps")
    assert rtps.find(f"{NS}useBuiltinTransports").text == "false"           # no shared memory transport
    transports = root.findall(f".//{NS}transport_descriptor")
    assert [t.find(f"{NS}type").text for t in transports] == ["UDPv4"]
    assert [a.text for a in transports[0].iter(f"{NS}address")] == ["10.1.0.2"]
    peers = [(loc.find(f".//{NS}address").text, int(loc.find(f".//{NS}port").text))
             for loc in rtps.find(f"{NS}builtin/{NS}initialPeersList")]
    assert peers == [("10.1.0.1", 7400 + 250 * 7 + 10), ("10.1.0.3", 7400 + 250 * 7 + 10)]
    meta = rtps.find(f"{NS}builtin/{NS}metatrafficUnicastLocatorList")
    assert [e.text for e in meta.iter(f"{NS}address")] == ["10.1.0.2"]    # unicast discovery only
    assert rtps.find(f"{NS}builtin/{NS}metatrafficMulticastLocatorList") is None
    assert port(7, USER_UNICAST) == 9161 and port(0, DISCOVERY_UNICAST, participant=1) == 7412


def _udp_echo(network, sender, receiver):
    """Send a datagram from host ``sender`` to host ``receiver``'s address; what arrived."""
    rx = subprocess.Popen([sys.executable, "-c", "import socket; s=socket.socket(socket.AF_INET,socket.SOCK_DGRAM); "
                           f"s.bind(('{network.addresses[receiver]}', 9999)); print('bound', flush=True); "
                           "s.settimeout(20); print(s.recv(64).decode())"],
                          stdout=subprocess.PIPE, text=True, preexec_fn=network.enter(receiver))
    assert rx.stdout.readline().strip() == "bound"
    subprocess.run([sys.executable, "-c", "import socket; socket.socket(socket.AF_INET,socket.SOCK_DGRAM).sendto("
                    f"b'hello', ('{network.addresses[receiver]}', 9999))"], check=True,
                   preexec_fn=network.enter(sender))
    return rx.communicate(timeout=30)[0].strip()


def test_hosts_reach_each_other_over_the_bridge_and_vanish_on_close(namespaces):
    network = Network(["a", "b"])
    holders = [h.pid for h in network.hosts.values()] + [network.hub.pid]
    try:
        names = {h.namespace for h in network.hosts.values()} | {network.hub.namespace}
        assert len(names) == 3 and os.readlink("/proc/self/ns/net") not in names
        assert _udp_echo(network, "a", "b") == "hello"
        assert network.addresses["b"] not in subprocess.run(["ip", "-o", "addr"], capture_output=True,
                                                            text=True).stdout     # not an address of this host
    finally:
        network.close()
    closed = _uptime()
    assert not any(_alive(p) for p in holders)
    # a process in those namespaces started before the close would be a leftover (a later one
    # would be in a namespace of another run that got the same id)
    assert not [pid for pid in _processes_in(names) if _started(pid) < closed]


def _processes_in(namespaces, run=None):
    """PIDs of every process on the machine in one of these network namespaces (with
    ``run``: only those of that run, by the UAVS_TEST_RUN its processes inherit; a
    namespace's id may be reused by another run once the first one is gone)."""
    found = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            if os.readlink(f"/proc/{pid}/ns/net") in namespaces and (run is None or _of_run(pid, run)):
                found.append(int(pid))
        except OSError:
            pass
    return found


def _uptime():
    with open("/proc/uptime") as f:
        return float(f.read().split()[0])


def _started(pid):
    """When process ``pid`` started, in seconds since boot (as /proc/uptime counts)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return int(f.read().rsplit(")", 1)[1].split()[19]) / os.sysconf("SC_CLK_TCK")
    except OSError:
        return float("inf")


def _of_run(pid, run):
    """Does process ``pid`` belong to the netns run tagged ``run`` (see _netns)?"""
    try:
        with open(f"/proc/{pid}/environ", "rb") as f:
            return f"UAVS_TEST_RUN={run}".encode() in f.read().split(b"\0")
    except OSError:
        return False


def _netns(out, *extra, duration=12, uavs=4, **popen):
    """The netns launcher; its processes are tagged UAVS_TEST_RUN=<out>, so that a check
    for leftovers sees this run's alone, even beside another copy of the suite."""
    return subprocess.Popen([resolve("uav_search_tools", "netns"), "--seed", "2", "--duration", str(duration),
                             "--uavs", str(uavs), "--out", str(out), "--no-figures", *extra],
                            start_new_session=True, env=dict(os.environ, UAVS_TEST_RUN=str(out)), **popen)


def _nodes_once_up(out, p, steps=3):
    """{pid: cmdline} of this launcher's nodes (not the namespace holders), once ``steps`` steps are on disk."""
    _wait_for_step(out, steps - 1, p)
    kids = subprocess.run(["pgrep", "-P", str(p.pid)], capture_output=True, text=True).stdout.split()
    cmdlines = {int(k): _cmdline(k) for k in kids}
    return {k: c for k, c in cmdlines.items() if "/lib/uav_search_" in c}, cmdlines


def _cmdline(pid):
    """The command line of ``pid``, "" if it is gone."""
    try:
        with open(f"/proc/{pid}/cmdline") as f:
            return f.read().replace("\0", " ")
    except FileNotFoundError:
        return ""


def _udp_sockets(pid):
    """(address, port) of every UDP socket in the network namespace of ``pid``."""
    with open(f"/proc/{pid}/net/udp") as f:
        rows = [line.split()[1] for line in f.readlines()[1:]]
    return [(socket.inet_ntoa(bytes.fromhex(a)[::-1]), int(p, 16)) for a, p in (r.split(":") for r in rows)]


def _eth0_bytes(pid):
    """(received, sent) bytes on eth0 in the namespace of ``pid``."""
    with open(f"/proc/{pid}/net/dev") as f:
        fields = next(line for line in f if line.strip().startswith("eth0:")).split(":")[1].split()
    return int(fields[0]), int(fields[8])


def _check_one_host_each(nodes, out):
    """Every node in its own namespace (the one hosts.json names), with a keystore of
    its own private key only, its UDP sockets bound to its host's address only,
    traffic on its eth0, and no shared memory of Fast DDS."""
    hosts = json.loads((out / "hosts.json").read_text())
    by_namespace = {h["namespace"]: (n, h) for n, h in hosts["hosts"].items()}
    seen = set()
    for pid, cmdline in nodes.items():
        name, host = by_namespace[os.readlink(f"/proc/{pid}/ns/net")]
        seen.add(name)
        keys = out / "hosts" / name / "keys"
        assert f"keystore:={keys} " in cmdline, cmdline
        assert os.listdir(keys / "private") == [f"{0 if name == 'world' else name[3:]}.key"]
        assert {a for a, _ in _udp_sockets(pid)} == {host["address"]}, (name, _udp_sockets(pid))
        assert min(_eth0_bytes(pid)) > 0, name
        with open(f"/proc/{pid}/maps") as f:
            assert "/dev/shm/fast" not in f.read(), name
        fds = [os.path.realpath(f"/proc/{pid}/fd/{fd}") for fd in os.listdir(f"/proc/{pid}/fd")]
        assert not any(fd.startswith("/dev/shm/fast") for fd in fds), name
    assert seen == {"world", "uav1", "uav2", "uav3", "uav4"} and os.readlink("/proc/self/ns/net") not in by_namespace


def test_one_host_per_uav_equals_the_in_process_runner(namespaces, tmp_path):
    from uav_search_tools.runner import MissionParams, paper_scenario, run
    out = tmp_path / "netns"
    t0 = time.monotonic()
    p = _netns(out, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    nodes, _ = _nodes_once_up(out, p)
    _check_one_host_each(nodes, out)
    stdout, err = p.communicate(timeout=300)
    print(f"netns mission of 12 s with 4 UAVs: {time.monotonic() - t0:.1f} s wall")
    assert p.returncode == 0, err + stdout
    multi = read_jsonl(out / "metrics.jsonl")
    records, _, _ = run(paper_scenario(2), MissionParams(duration=12.0))
    assert len(multi) == len(records) == 24
    for a, b in zip(multi, records):
        for k in KEYS + ["uav_states"]:
            assert a[k] == b[k], (a["step"], k, a[k], b[k])
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["rejections"] == {} and summary["invariant_violations"] == 0
    for log in out.glob("*.log"):
        assert "WARN" not in log.read_text(), log.read_text()


def test_a_killed_netns_launcher_leaves_no_namespace_and_keeps_the_results(namespaces, tmp_path):
    out = tmp_path / "killed"
    links_before = subprocess.run(["ip", "-o", "link"], capture_output=True, text=True).stdout
    p = _netns(out, duration=600, uavs=2, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    nodes, kids = _nodes_once_up(out, p)
    hosts = json.loads((out / "hosts.json").read_text())
    names = {h["namespace"] for h in hosts["hosts"].values()} | {hosts["hub"]}
    assert len(kids) == len(nodes) + len(names) == 3 + 4            # the nodes and a holder per namespace
    p.kill()                                   # SIGKILL: the launcher cannot clean up itself
    p.wait()
    _wait_gone(list(kids))                     # PR_SET_PDEATHSIG: nodes and holders get SIGTERM
    assert _processes_in(names, out) == []     # so no namespace, veth or bridge of the run is left
    assert subprocess.run(["ip", "-o", "link"], capture_output=True, text=True).stdout == links_before
    _interrupted_results(out)


def _holders(run):
    """PIDs of the namespace holders (hosts.py) of the netns run ``run`` alive on this machine."""
    found = subprocess.run(["pgrep", "-f", "python.* -m uav_search_tools[.]hosts"], capture_output=True, text=True)
    return {pid for pid in found.stdout.split() if _of_run(pid, run)}


def test_a_network_that_cannot_be_set_up_is_reported_and_leaves_nothing(namespaces, tmp_path):
    p = _netns(tmp_path / "bad", "--netem", "no-such-netem-option", stdout=subprocess.PIPE, stderr=subprocess.PIPE,
               text=True)
    stdout, err = p.communicate(timeout=60)
    assert p.returncode == 2 and "cannot set up the hosts' network here: tc qdisc add" in err, err
    assert "Traceback" not in err and not (tmp_path / "bad" / "metrics.jsonl").exists()
    assert not _holders(tmp_path / "bad")      # the namespaces made before the failure are gone


@pytest.fixture(scope="module")
def netem(namespaces):
    """Skip unless the kernel has the netem queueing discipline (sch_netem)."""
    try:
        Network(["probe"], netem=["delay", "1ms"]).close()
    except NamespacesUnavailable as e:
        pytest.skip(f"tc netem unavailable here: {e}")


def test_a_link_model_slows_the_links_and_keeps_the_metrics(netem, tmp_path):
    """Lockstep waits for every message, so 20 ms of delay per link changes the time, not the mission."""
    from uav_search_tools.runner import MissionParams, paper_scenario, run
    p = _netns(tmp_path / "netem", "--netem", "delay", "20ms", duration=6, stdout=subprocess.PIPE,
               stderr=subprocess.PIPE, text=True)
    stdout, err = p.communicate(timeout=300)
    assert p.returncode == 0, err + stdout
    records, _, _ = run(paper_scenario(2), MissionParams(duration=6.0))
    multi = read_jsonl(tmp_path / "netem" / "metrics.jsonl")
    assert [{k: r[k] for k in KEYS} for r in multi] == [{k: r[k] for k in KEYS} for r in records]


@pytest.mark.parametrize("subnet", ["10.77.0.0/30", "10.77.0.1/24", "fd00::/64", "nonsense"])
def test_a_subnet_without_room_or_sense_is_refused(subnet):
    r = subprocess.run([resolve("uav_search_tools", "netns"), "--subnet", subnet, "--uavs", "4"], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 2 and "--subnet" in r.stderr.splitlines()[-1] and "Traceback" not in r.stderr, r.stderr


def test_a_crashed_agent_is_restarted_on_its_own_host(namespaces, tmp_path):
    out = tmp_path / "crash"
    p = _netns(out, duration=20, uavs=3, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    nodes, _ = _nodes_once_up(out, p)
    uav3 = json.loads((out / "hosts.json").read_text())["hosts"]["uav3"]["namespace"]
    victim = next(k for k, c in nodes.items() if "uav_id:=3 " in c)
    os.kill(victim, signal.SIGKILL)
    deadline = time.monotonic() + 60
    while not (again := [k for k, c in _nodes_once_up(out, p)[0].items() if "uav_id:=3 " in c and k != victim]):
        assert time.monotonic() < deadline
        time.sleep(0.1)
    assert os.readlink(f"/proc/{again[0]}/ns/net") == uav3         # the same host, the same address
    stdout, err = p.communicate(timeout=120)
    assert p.returncode == 0 and "uav3 killed by SIGKILL; restarting it" in err, err + stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["steps"] == 40 and summary["invariant_violations"] == 0
    assert summary["restarts"]["uav3"] == 1 and summary["agents"]["uav3"]["last_step"] == 39
