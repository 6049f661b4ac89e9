"""World-side message builders: observations, metrics, ground truth and the
communication graph (uav_search_msgs), and the metrics record back from a message."""
import json

from builtin_interfaces.msg import Time
from uav_search_msgs.msg import (CommunicationGraph, Detection, GroundTruth, MissionMetrics, MissionState,
                                 Observation, Obstacle, TargetTruth)

from uav_search_agent.ros.codec import polygon_set_msg
from uav_search_agent.ros.messages import stamped, state_msg


def sim_time(k, period):
    """builtin_interfaces/Time of step k (t = k T), exact to the nanosecond."""
    ns = round(k * period * 1e9)
    return Time(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def mission_state_msg(state, status, step, steps, ids, region, uav_model, mission_id, mode, period, stamp=None,
                      beat=0):
    """MissionState: state is MissionState.RUNNING or FINISHED; uav_model a {name: value} dict; beat: the heartbeat's count."""
    m = MissionState(state=state, status=status, step=int(step), steps=int(steps), uav_ids=[int(i) for i in ids],
                     region=[float(v) for v in region], uav_model=json.dumps(uav_model, sort_keys=True),
                     mission_id=mission_id, mode=mode, period=float(period), beat=int(beat))
    return stamped(m, stamp)


def graph_msg(k, ids, links, stamp=None):
    """The communication graph G_k (eq. 6) of the links [(a, b, distance)]."""
    m = CommunicationGraph(step=int(k), uav_ids=[int(i) for i in ids], edge_a=[a for a, _, _ in links],
                           edge_b=[b for _, b, _ in links], distance=[float(d) for _, _, d in links])
    return stamped(m, stamp)


def truth_msg(k, scenario, states, stamp=None):
    """GroundTruth at step k: region, obstacles, targets (with their detectable cones), UAV states."""
    m = GroundTruth(step=int(k), region=[float(v) for v in scenario.params.region])
    for row in scenario.obstacles:
        m.obstacles.append(Obstacle(footprint=[float(v) for v in row[:4]], height=float(row[4])))
    for t in scenario.targets:
        tt = TargetTruth(target_id=t.target_id, detectable_cones=[bool(b) for b in t.detectable_cones])
        tt.position.x, tt.position.y = float(t.x), float(t.y)
        m.targets.append(tt)
    m.uavs = [state_msg(i, k, states[i], stamp) for i in sorted(states)]
    return stamped(m, stamp)


def observation_msg(obs, neighbours, footprint, noise_bound, stamp=None):
    m = Observation(uav_id=obs.uav_id, step=obs.step, state=state_msg(obs.uav_id, obs.step, obs.state, stamp),
                    footprint=polygon_set_msg(footprint), neighbours=[int(n) for n in sorted(neighbours)])
    w1, w2 = noise_bound
    for j, (y1, y2) in sorted(obs.detections.items()):
        m.detections.append(Detection(target_id=int(j), measurement=[y1, y2],
                                      box=[y1 - w1, y2 - w2, y1 + w1, y2 + w2]))
    return stamped(m, stamp)


# --- Fig. 5 metrics ------------------------------------------------------------------
METRIC_FIELDS = {"time": float, "unexplored_area": float, "unexplored_area_per_cone": list,
                 "unexplored_area_low_cones": float, "unexplored_area_high_cones": float,
                 "target_set_area": float, "uncertainty": float, "targets_detected": int,
                 "invariant_violations": int, "unexplored_area_max": float, "certified": bool}


def metrics_msg(rec, stamp=None):
    """MissionMetrics of a per-step record (truth.step_metrics)."""
    m = MissionMetrics(step=int(rec["step"]), **{name: rec[name] for name in METRIC_FIELDS})
    return stamped(m, stamp)


def metrics_from_msg(m):
    """The per-step record's metric fields of a MissionMetrics (rclpy's or rosbags')."""
    rec = {"step": int(m.step)}
    for name, kind in METRIC_FIELDS.items():
        v = getattr(m, name)
        rec[name] = [float(x) for x in v] if kind is list else kind(v)
    return rec
