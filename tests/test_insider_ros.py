"""Issue 18 on the ROS graph: the records' relay (ROS-free), and the insider attacks run from outside
by ``attack`` (a launcher mission, one process per node, and an insider signing with UAV 2's key
stolen from the mission keystore). With f = 1 the honest UAVs' sets hold; with f = 0 the same
attack breaks them (so the test can fail)."""
import json
import subprocess

from test_nodes import make_scenario
from test_ros_run import resolve
from uav_search_tools.attack import figures
from uav_search_world.relay import Relay, addressees, component
from uav_search_world.link_faults import LinkFaultParams

LIAR = 2
UAVS = [(1, 60.0, 150.0, 0.0), (2, 90.0, 160.0, 0.0), (3, 120.0, 150.0, 0.0)]   # in range of each other


# --- the relay (ROS-free) ------------------------------------------------------------------
def test_a_record_reaches_the_authors_whole_component_an_estimate_only_its_neighbours():
    links = [(1, 2, 90.0), (2, 3, 80.0), (4, 5, 10.0)]          # 1 - 2 - 3 and 4 - 5
    assert component(links, 1) == [2, 3] and component(links, 4) == [5] and component(links, 6) == []
    assert addressees("estimate", links, 1) == [2] and addressees("record", links, 1) == [2, 3]
    relay = Relay(LinkFaultParams())
    copies = relay.send(0, "record", 1, b"raw", links) + relay.send(0, "estimate", 1, b"est", links)
    assert copies == [(2, ("record", b"raw")), (3, ("record", b"raw")), (2, ("estimate", b"est"))]


def test_records_pass_the_same_lossy_links_each_author_receiver_pair_its_own():
    links = [(1, 2, 90.0), (2, 3, 80.0)]
    relay = Relay(LinkFaultParams(loss=0.5, seed=3))
    got = [r for k in range(200) for r, _ in relay.send(k, "record", 1, b"raw", links)]
    assert 60 < got.count(2) < 140 and 60 < got.count(3) < 140     # each link drops about half
    assert relay.counts["lost"] + relay.counts["delivered"] == relay.counts["submitted"] == 400


# --- the attacks, multi-process ----------------------------------------------------------------
def attack(tmp_path, f, *attacks, duration=6.0):
    """Run ``attack`` (lockstep, 3 UAVs in range, the cover planner); {attack: figures}."""
    path, _ = make_scenario(tmp_path, UAVS)
    out = tmp_path / f"f{f}"
    r = subprocess.run([resolve("uav_search_tools", "attack"), "--attacks", *attacks, "--byzantine-tolerance",
                        str(f), "--liar", str(LIAR), "--victim", "1", "--uavs", "3", "--scenario-file", path,
                        "--duration", str(duration), "--out", str(out)], capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    return {a: figures(str(out / a), LIAR) for a in attacks}


def test_with_f_1_direct_and_relayed_all_explored_lies_break_no_honest_uavs_sets(tmp_path):
    got = attack(tmp_path, 1, "direct", "relay")
    for name, f in got.items():
        assert f["status"] == "completed", (name, f)
        assert set(f["violations_by_uav"]) == {1, 2, 3}, (name, f)
        assert f["honest_violations"] == 0, (name, f)
    assert got["relay"]["violations_by_uav"][LIAR] > 0      # the monitor sees the lie the world relayed as UAV 2's
    with open(tmp_path / "f1" / "direct" / "summary.json") as fh:
        assert json.load(fh)["record_bytes"]["per_uav_per_second"] > 0     # the records flowed


def test_with_f_0_the_same_direct_lie_breaks_the_victims_sets(tmp_path):
    f = attack(tmp_path, 0, "direct")["direct"]
    assert f["violations_by_uav"].get(1, 0) > 0 and f["honest_violations"] > 0, f
    with open(tmp_path / "f0" / "direct" / "summary.json") as fh:
        assert "record_bytes" not in json.load(fh)          # f = 0: no record was sent
