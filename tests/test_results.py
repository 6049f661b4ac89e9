"""What people look at: Fig. 4 and Fig. 5 from short missions (their content,
not only the files), the animation, the Monte Carlo command killed and
resumed, and rosbag2 recordings of a multi-process mission read back."""
import json
import os
import signal
import subprocess

import numpy as np
import pytest
import shapely

from test_ros_run import resolve
from uav_search_agent.model.polygons import members

DURATION = 10.0      # s, 20 steps


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    """An in-process mission with the sets of step 15 recorded."""
    from uav_search_tools.runner import MissionParams, paper_scenario, run
    out = tmp_path_factory.mktemp("run")
    records, _, mission = run(paper_scenario(3), MissionParams(duration=DURATION), str(out), True, sets_steps={15})
    return str(out), records, mission


def test_map_figure_draws_the_mission(short_run, tmp_path):
    from uav_search_tools import figures
    from uav_search_tools.mission_data import load
    out, records, mission = short_run
    data = load(out)
    fig, content = figures.map_figure(data, uav=2, step=15)
    left, right = fig.axes
    obstacles = [p for p in left.patches if (p.get_gid() or "").startswith("obstacle")]
    assert len(obstacles) == len(mission.scenario.obstacles) == 7
    for p, row in zip(obstacles, mission.scenario.obstacles):
        assert p.get_xy() == pytest.approx((row[0], row[1])) and p.get_width() == pytest.approx(row[2] - row[0])
    for i in mission.world.uav_ids:           # each track is the UAV's states up to step 15
        want = np.array([r["uav_states"][str(i)][:2] for r in records[:16]])
        line = next(l for l in left.lines if l.get_gid() == f"track{i}")
        assert np.allclose(np.column_stack(line.get_data()), want)
    pos = records[15]["uav_states"]["2"][:3]
    # the occluded area against ground sampled every metre, each point's sight line tested on its own
    assert content["occluded_area"] == pytest.approx(sampled_hidden_area(pos, data.obstacles, data.region), rel=5e-3)
    filled = [l for l in left.lines if l.get_marker() == "o" and l.get_markerfacecolor() != "none"]
    assert len(filled) == len(set(records[15]["detected_target_ids"])) > 0
    # phi(union of the Xbar_l) as 90000 minus what is left of X_T once every piece of every Xbar_l is cut out
    rest = shapely.box(*data.region)
    for g in data.sets[15][2]["unexplored"]:
        for piece in members(g):
            rest = rest.difference(piece)
    assert content["unexplored_area"] == pytest.approx(90000.0 - rest.area, rel=1e-9, abs=1e-6)
    assert 0 < sum(g.area for g in data.sets[15][2]["unexplored"]) < 8 * 90000     # some ground seen
    assert {p.get_gid() for p in right.patches} >= {"unexplored"} | {f"target_set{j}" for j in content["target_sets"]}
    png, svg = figures.save(fig, str(tmp_path / "map"))
    assert open(png, "rb").read(8) == b"\x89PNG\r\n\x1a\n"
    assert all(f'id="obstacle{k}"' in open(svg).read() for k in range(7))


def sampled_hidden_area(pos, boxes, region, cell=1.0):
    """Ground hidden from ``pos``, counted on cell centres: the sight line from a ground
    point g to pos crosses the box (height h) iff its part below h, the 2-D segment
    g -> g + min(h, z) / z (pos - g), meets the box's footprint."""
    x0, y0, x1, y1 = region
    gx, gy = np.meshgrid(np.arange(x0 + cell / 2, x1, cell), np.arange(y0 + cell / 2, y1, cell))
    g = np.column_stack([gx.ravel(), gy.ravel()])
    p = np.asarray(pos, dtype=float)
    hidden = np.zeros(len(g), dtype=bool)
    for bx0, by0, bx1, by1, h in boxes:
        low = g + min(h, p[2]) / p[2] * (p[:2] - g)
        hidden |= shapely.intersects(shapely.linestrings(np.stack([g, low], axis=1)), shapely.box(bx0, by0, bx1, by1))
    return hidden.sum() * cell * cell


@pytest.mark.parametrize("pos, height, area", [
    # UAV above the centre of the box [100,140]^2: a top corner c projects to p + z / (z - h) (c - p)
    ((120.0, 120.0, 100.0), 50.0, 80.0 ** 2),      # factor 2: [80,160]^2
    ((120.0, 120.0, 100.0), 75.0, 160.0 ** 2),     # factor 4: [40,200]^2
    # from (0, 120): top projected to [200,280] x [80,160]; hull with the footprint =
    # trapezoid x in [100,200] (widths 40 -> 80): 6000, plus the 80 x 80 square: 12400
    ((0.0, 120.0, 100.0), 50.0, 12400.0),
])
def test_ground_shadow_of_one_box_by_hand(pos, height, area):
    from uav_search_world.visibility import ground_shadows
    boxes = np.array([[100.0, 100.0, 140.0, 140.0, height]])
    assert ground_shadows(pos, boxes, (0.0, 0.0, 300.0, 300.0)).area == pytest.approx(area)
    assert sampled_hidden_area(pos, boxes, (0.0, 0.0, 300.0, 300.0)) == pytest.approx(area, rel=5e-3)


def test_curves_are_the_mean_and_rms_of_the_runs_metrics(short_run):
    from uav_search_tools import figures
    from uav_search_tools.runner import MissionParams, paper_scenario, run
    _, a, _ = short_run
    b, _, _ = run(paper_scenario(4), MissionParams(duration=DURATION))
    c, _, _ = run(paper_scenario(3), MissionParams(duration=DURATION, planner="lawnmower"))
    fig, data = figures.curves_figure([a, b], [c])
    for key in ("unexplored_area", "unexplored_area_low_cones", "unexplored_area_high_cones", "target_set_area"):
        va, vb = np.array([r[key] for r in a]), np.array([r[key] for r in b])
        got = data["SM-MPC"][key]
        assert np.allclose(got["mean"], (va + vb) / 2) and np.allclose(got["rms"], np.abs(va - vb) / 2)
        assert np.allclose(got["time"], [r["time"] for r in a])
        assert np.allclose(data["lawnmower"][key]["mean"], [r[key] for r in c])
        line = next(l for l in fig.axes[0].lines if l.get_gid() == f"SM-MPC:{key}")
        assert np.allclose(line.get_ydata(), got["mean"])
    assert len(fig.axes) == 2


def test_animation_has_one_frame_per_chosen_step(short_run, tmp_path):
    from PIL import Image
    from uav_search_tools.animation import animate
    from uav_search_tools.mission_data import load
    steps = animate(load(short_run[0]), tmp_path / "m.gif", every=5)
    assert steps == [0, 5, 10, 15]
    with Image.open(tmp_path / "m.gif") as gif:
        assert gif.n_frames == 4


def _montecarlo(out, **popen):
    return subprocess.Popen([resolve("uav_search_tools", "montecarlo"), "--runs", "3", "--duration", "4",
                             "--planners", "mpc", "lawnmower", "--jobs", "2", "--out", str(out)], start_new_session=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **popen)


def test_montecarlo_killed_and_resumed_gives_the_uninterrupted_summary(tmp_path):
    whole = _montecarlo(tmp_path / "whole")
    _, err = whole.communicate(timeout=300)
    assert whole.returncode == 0 and "6/6 runs" in err and "ETA" in err, err
    cut = _montecarlo(tmp_path / "cut")
    seen = ""
    while "runs  elapsed" not in seen:          # the progress line: a first run is published
        ch = cut.stderr.read(1)
        assert ch, "the Monte Carlo stopped before its first run: " + seen
        seen += ch
    os.killpg(cut.pid, signal.SIGKILL)          # the command and its workers, mid-run
    cut.wait()
    finished_before = len(glob_summaries(tmp_path / "cut"))
    assert finished_before < 6, "the Monte Carlo ended before it could be killed"
    resumed = _montecarlo(tmp_path / "cut")
    out, err = resumed.communicate(timeout=300)
    assert resumed.returncode == 0, err
    assert f"{6 - finished_before} to do, {finished_before} done before" in out
    a = json.loads((tmp_path / "whole" / "summary.json").read_text())
    b = json.loads((tmp_path / "cut" / "summary.json").read_text())
    assert a["results"] == b["results"] and a["results"]["mpc"]["runs"] == 3
    for p in sorted((tmp_path / "whole" / "runs").glob("*/*/metrics.jsonl")):
        assert p.read_text() == (tmp_path / "cut" / p.relative_to(tmp_path / "whole")).read_text()
    assert (tmp_path / "cut" / "curves.png").stat().st_size > 0 and "| mpc | 3 |" in out


def glob_summaries(out):
    return list((out / "runs").glob("*/seed*/summary.json")) if (out / "runs").exists() else []


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_recording_of_a_multiprocess_mission_reads_back(tmp_path, storage):
    from rclpy.serialization import deserialize_message
    from uav_search_agent.estimation.stream import EstimateStream
    from uav_search_msgs.msg import SharedEstimate
    from uav_search_tools import recording
    from uav_search_tools.mission_data import load, read_jsonl
    from uav_search_tools.runner import Mission, MissionParams, paper_scenario
    out = tmp_path / "m"
    r = subprocess.run([resolve("uav_search_tools", "start"), "--seed", "2", "--duration", "6", "--out", str(out),
                        "--record", "--storage", storage], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr + r.stdout
    bag, steps, fleet = str(out / "recording"), 12, [1, 2, 3, 4]
    counts = recording.topic_counts(bag)
    edges = [list(zip(g.edge_a, g.edge_b)) for g in _graphs(bag)]
    assert len(edges) == steps
    want = recording.expected_counts(fleet, steps, recording.graph_degrees(edges))
    assert {t: counts[t] for t in want} == want
    assert all(counts[f"/uav{i}/observation"] == steps for i in fleet)     # one per step per publisher
    # the world's metrics as recorded are the metrics it wrote
    data = load(bag, {7})
    written = read_jsonl(out / "metrics.jsonl")
    assert [r["unexplored_area"] for r in data.records] == [r["unexplored_area"] for r in written]
    assert [r["uav_states"] for r in data.records] == [r["uav_states"] for r in written]
    # UAV 3's estimate of step 7 decodes to the sets it held: those of the same mission in-process
    mission = Mission(paper_scenario(2), MissionParams(duration=6.0))
    for _ in range(8):
        mission.step()
    held = mission.last_shared[3]
    stream = EstimateStream(mission.agents[3].params.estimator, 8)
    for _, _, _, raw in recording.read_messages(bag, {"/uav3/outbox/estimate"}):     # the deltas, in order
        m = deserialize_message(raw, SharedEstimate)
        got, whole = stream.receive(3, m)
        if m.step == 7:
            break
    assert whole and m.step == 7
    assert np.all(shapely.equals_exact(got.unexplored.pieces, held.unexplored.pieces, 0.0))
    assert sorted(got.targets) == sorted(held.targets)
    assert all(got.targets[j].equals_exact(held.targets[j], 0.0) for j in held.targets)
    assert data.sets[7][3]["unexplored"][0].equals(shapely.union_all(held.unexplored.pieces[0]))


def _graphs(bag):
    from rclpy.serialization import deserialize_message
    from uav_search_msgs.msg import CommunicationGraph
    from uav_search_tools import recording
    return [deserialize_message(raw, CommunicationGraph)
            for _, _, _, raw in recording.read_messages(bag, {"/world/communication_graph"})]


def test_plot_commands_read_a_results_directory(short_run, tmp_path):
    out = short_run[0]
    for argv in (["map", "--from", out, "--step", "15", "--out", str(tmp_path / "map")],
                 ["curves", "--from", out, "--out", str(tmp_path / "curves")],
                 ["animation", "--from", out, "--every", "10", "--out", str(tmp_path / "m.gif")]):
        r = subprocess.run([resolve("uav_search_tools", "plot"), *argv], capture_output=True, text=True, timeout=120)
        assert r.returncode == 0, r.stderr
    assert all((tmp_path / f).stat().st_size > 0 for f in ("map.png", "map.svg", "curves.png", "curves.svg", "m.gif"))


def test_stop_when_certified_ends_a_multiprocess_mission_at_the_in_process_time_to_certify(tmp_path):
    """A 100 m x 100 m region, 2 UAVs with the cover planner: the world stops at the
    first certified step, as the in-process runner does, with the same records."""
    from uav_search_tools.runner import MissionParams, run
    from uav_search_world.scenario import ScenarioParams, generate
    sc = generate(5, ScenarioParams(region=(0.0, 0.0, 100.0, 100.0), uav_start_region=(0.0, 0.0, 100.0, 100.0),
                                    obstacle_count=1, target_count=2, uav_count=2))
    sc.save(str(tmp_path / "small.yaml"))
    records, summary, _ = run(sc, MissionParams(duration=300.0, planner="cover", stop_when_certified=True))
    out = tmp_path / "certified"
    r = subprocess.run([resolve("uav_search_tools", "start"), "--scenario-file", str(tmp_path / "small.yaml"),
                        "--uavs", "2", "--planner", "cover", "--duration", "300", "--stop-when-certified",
                        "--no-figures", "--out", str(out)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr + r.stdout
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "completed" and not s["failed"] and s["complete"]
    assert s["time_to_certify"] == summary["time_to_certify"] < 300.0 and s["steps"] == len(records)
    assert s["reason"] == f"certified at {summary['time_to_certify']:g} s (stop_when_certified)"
    assert f"ended: {s['reason']}" in r.stdout
    multi = [json.loads(line) for line in (out / "metrics.jsonl").read_text().splitlines()]
    assert [m["unexplored_area_max"] for m in multi] == [rec["unexplored_area_max"] for rec in records]


def test_a_file_too_large_ends_a_multiprocess_mission_with_its_reason_and_whole_lines(tmp_path):
    """Every process of the mission may write files of 300 KiB at most (RLIMIT_FSIZE:
    writes beyond fail, as on a full disk): the last step's sets row (~470 KB) does not
    fit. The world ends the mission aborted, names the file, keeps every whole line,
    and the launcher prints the reason."""
    import resource
    limit = 300 << 10

    def small_files():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    out = tmp_path / "full"
    r = subprocess.run([resolve("uav_search_tools", "start"), "--seed", "1", "--duration", "20", "--no-figures",
                        "--out", str(out)], capture_output=True, text=True, timeout=600, preexec_fn=small_files)
    assert r.returncode == 1, r.stderr + r.stdout
    s = json.loads((out / "summary.json").read_text())
    reason = f"File too large writing {out / 'sets.jsonl'}"
    assert s["status"] == "aborted" and s["failed"] and s["reason"] == reason and s["steps"] == 40
    assert f"ended: {reason}" in r.stdout
    assert [json.loads(line)["step"] for line in (out / "metrics.jsonl").read_text().splitlines()] == list(range(40))
    assert (out / "sets.jsonl").read_bytes() == b""          # the partial row cut back: no half line
    assert all(json.loads((out / f"uav{i}.stats.json").read_text())["uav"] == i for i in range(1, 5))
