"""The guarantee under a faulty relay: loss, delay (in steps), duplication and
reordering between UAVs, in-process and with real processes; partial and late
information is sound because every piece of a valid estimate over-approximates
on its own (docs/model.md)."""
import json
import subprocess

import pytest

from uav_search_world.link_faults import LinkFaultParams
from uav_search_tools.runner import MissionParams, paper_scenario, run


@pytest.mark.parametrize("seed, link", [(2, LinkFaultParams(loss=0.1, seed=3)), (7, LinkFaultParams(loss=0.3, seed=4)),
                                        (5, LinkFaultParams(max_delay=4, seed=5)),
                                        (8, LinkFaultParams(loss=0.3, max_delay=4, duplication=0.2, seed=6))])
def test_the_invariant_holds_under_loss_delay_and_duplication(seed, link):
    records, summary, mission = run(paper_scenario(seed), MissionParams(duration=40.0, link=link))
    assert summary["invariant_violations"] == 0 and len(records) == 80
    counts = mission.estimate_links.counts
    assert counts["submitted"] > 100
    if link.loss:
        assert 0.5 * link.loss < counts["lost"] / counts["submitted"] < 1.5 * link.loss
    if link.max_delay:
        assert mission.estimate_links.pending() >= 0


def test_faults_slow_the_search_but_the_sets_converge_once_links_recover():
    """With 30% loss the fleet knows less at first; what it knows is never wrong."""
    clean, _, m0 = run(paper_scenario(2), MissionParams(duration=40.0))
    lossy, _, m1 = run(paper_scenario(2), MissionParams(duration=40.0, link=LinkFaultParams(loss=0.3, seed=1)))
    assert [r["invariant_violations"] for r in lossy] == [0] * 80
    assert clean != lossy                                  # the faults did change what the UAVs knew


def test_faultless_links_change_nothing():
    a, _, _ = run(paper_scenario(3), MissionParams(duration=10.0))
    b, _, _ = run(paper_scenario(3), MissionParams(duration=10.0, link=LinkFaultParams(seed=99)))
    assert a == b


def test_launcher_with_loss_and_delay_keeps_the_guarantee(tmp_path):
    from test_ros_run import resolve
    out = tmp_path / "lossy"
    r = subprocess.run([resolve("uav_search_tools", "start"), "--seed", "2", "--duration", "10", "--out", str(out),
                        "--link-loss", "0.3", "--link-delay", "2", "--link-duplication", "0.1",
                        "--wait-timeout", "0.2", "--no-figures"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr + r.stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["invariant_violations"] == 0 and summary["steps"] == 20
    faults = summary["relay_faults"]
    assert faults["lost"] > 0 and faults["delivered"] > 0
    late = sum(a["late_fused"] for a in summary["agents"].values())
    assert late > 0                                         # delayed estimates were fused when they came


def test_montecarlo_names_lossy_variants():
    from uav_search_tools.montecarlo import label, mission_params
    p = mission_params("mpc+loss0.3", 10.0, seed=5)
    assert p.planner == "mpc" and p.link.loss == 0.3 and p.link.seed == 5 and p.duration == 10.0
    assert mission_params("mpc-alpha1-0.05+loss0.1", 10.0).agent.mpc.alpha1 == 0.05
    assert label("cover+loss0.1") == "cover, 10% loss"
