"""rosbag2 recordings of a mission, written and read with ``rosbags`` (no ROS
install needed; ``ros2 bag info`` and Foxglove read them).

What a mission publishes, topic by topic, and how many messages a complete
recording holds: every per-step topic one message per step; each UAV's inbox
one message per neighbour per step (the communication graph says who); the
world's latched mission state (MISSION_TOPIC: its UAV model gives the
estimator parameters the estimates are decoded with) at the start, each second
of a long step (the heartbeat) and at the end. Each UAV's readable summary
(UAV_READABLE_TOPICS) is recorded too but not counted: a UAV publishes it only
once someone subscribes; so are the relay's notices (UAV_NOTICE_TOPICS,
lockstep: one per receiver whenever the links lose or delay a copy).

LATCHED: the topics the world publishes transient local, with their history
depth; a recording offers them so (offered_qos_profiles in metadata.yaml), so
that ``ros2 bag play`` latches them again for late subscribers (Jazzy's player
at depth 10 whatever is offered: config/replay_qos.yaml overrides it).
"""
import glob
import json
import os

import numpy as np


WORLD_TOPICS = (("/clock", "rosgraph_msgs/msg/Clock"),
                ("/world/communication_graph", "uav_search_msgs/msg/CommunicationGraph"),
                ("/world/ground_truth", "uav_search_msgs/msg/GroundTruth"),
                ("/world/metrics", "uav_search_msgs/msg/MissionMetrics"))
UAV_TOPICS = (("observation", "uav_search_msgs/msg/Observation"),
              ("control", "uav_search_msgs/msg/ControlCommand"),
              ("outbox/estimate", "uav_search_msgs/msg/SharedEstimate"),
              ("outbox/plan", "uav_search_msgs/msg/PlannedInputs"),
              ("inbox/estimate", "uav_search_msgs/msg/SharedEstimate"),
              ("inbox/plan", "uav_search_msgs/msg/PlannedInputs"))
UAV_READABLE_TOPICS = (("estimate_summary", "uav_search_msgs/msg/EstimateSummary"),)
UAV_NOTICE_TOPICS = (("relay_notice", "uav_search_msgs/msg/RelayNotice"),)
MISSION_TOPIC = ("/world/mission", "uav_search_msgs/msg/MissionState")     # latched: subscribe with ros.qos.latched
LATCHED = {MISSION_TOPIC[0]: 1, "/world/metrics": None}   # topic -> history depth; None: the mission's steps
STEP_DEPTH = 1000                                          # the history depth of every other topic
MARKER_TYPE = "visualization_msgs/msg/MarkerArray"


def mission_topics(fleet, markers=True):
    """[(topic, type)] of a mission with UAVs ``fleet``."""
    out = list(WORLD_TOPICS) + [MISSION_TOPIC] + [(f"/uav{i}/{name}", t) for i in fleet
                                                  for name, t in UAV_TOPICS + UAV_READABLE_TOPICS + UAV_NOTICE_TOPICS]
    if markers:
        out += [("/world/markers", MARKER_TYPE)] + [(f"/uav{i}/markers", MARKER_TYPE) for i in fleet]
    return out


def durability(topic, steps):
    """(latched, history depth) the recorder subscribes to ``topic`` with, and offers it
    with in the recording; ``steps``: the mission's length (0: unknown)."""
    if topic not in LATCHED:
        return False, STEP_DEPTH
    return True, LATCHED[topic] or max(1, steps or STEP_DEPTH)


def offered_qos(topic, steps):
    """[rosbags Qos] of ``topic`` for the recording's metadata: reliable, keep last,
    transient local for the LATCHED topics, volatile for the others."""
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
    latched, depth = durability(topic, steps)
    forever = QosTime(9223372036, 854775807)              # rmw's "infinite" duration, as ros2 bag writes it
    return [Qos(QosHistory.KEEP_LAST, depth, QosReliability.RELIABLE,
                QosDurability.TRANSIENT_LOCAL if latched else QosDurability.VOLATILE,
                forever, forever, QosLiveliness.AUTOMATIC, forever, False)]


def expected_counts(fleet, steps, degrees, truth=True):
    """Messages per topic in a complete recording; ``degrees[i]``: the number of
    (step, neighbour) pairs of UAV i over the mission (from the graph)."""
    out = {t: steps for t, _ in WORLD_TOPICS if truth or t != "/world/ground_truth"}
    for i in fleet:
        for name, _ in UAV_TOPICS:
            out[f"/uav{i}/{name}"] = degrees.get(i, 0) if name.startswith("inbox") else steps
    return out


def graph_degrees(edges_per_step):
    """{uav: number of (step, neighbour) pairs} from each step's edge list."""
    deg = {}
    for edges in edges_per_step:
        for a, b in edges:
            deg[a] = deg.get(a, 0) + 1
            deg[b] = deg.get(b, 0) + 1
    return deg


def typestore():
    """The Jazzy types plus uav_search_msgs, read from the installed .msg files."""
    from ament_index_python.packages import get_package_share_directory
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for path in sorted(glob.glob(os.path.join(get_package_share_directory("uav_search_msgs"), "msg", "*.msg"))):
        name = os.path.splitext(os.path.basename(path))[0]
        with open(path) as f:
            types.update(get_types_from_msg(f.read(), f"uav_search_msgs/msg/{name}"))
    store.register(types)
    return store


def storage_plugin(name):
    from rosbags.rosbag2 import StoragePlugin
    plugins = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}
    if name not in plugins:
        raise ValueError(f"storage must be one of {sorted(plugins)}, got {name!r}")
    return plugins[name]


def open_writer(path, storage="mcap"):
    from rosbags.rosbag2 import Writer
    if os.path.exists(path):
        raise ValueError(f"recording {path} exists already")
    writer = Writer(path, version=9, storage_plugin=storage_plugin(storage))
    writer.open()
    return writer


def read_messages(path, topics=None):
    """(topic, type, timestamp ns, raw CDR bytes) in recording order."""
    from rosbags.rosbag2 import Reader
    with Reader(path) as reader:
        conns = [c for c in reader.connections if topics is None or c.topic in topics]
        for conn, stamp, raw in reader.messages(connections=conns):
            yield conn.topic, conn.msgtype, stamp, raw


def topic_counts(path):
    from rosbags.rosbag2 import Reader
    with Reader(path) as reader:
        return {c.topic: c.msgcount for c in reader.connections}


def load_recording(path, sets_steps=None):
    """The fields of a MissionData (mission_data.load builds it) from a recording: region, obstacles and targets from the ground
    truth, metrics and tracks per step, and each UAV's shared estimate (decoded
    at the steps in ``sets_steps`` or where it is true if it is a function, at
    the last step for "last", or at every step for None) as its sets: each UAV's
    deltas applied in order to an estimate stream built with the recorded mission's
    estimator parameters rebuild its whole state; a step over a gap is left out."""
    import shapely
    from uav_search_agent.estimation.stream import EstimateStream, estimator_of_model
    from uav_search_agent.protocol.wire import MessageError
    from uav_search_world.ros.messages import metrics_from_msg
    store = typestore()
    truth, metrics, estimates, mission = {}, {}, {}, None
    for topic, msgtype, _, raw in read_messages(path):
        if topic == MISSION_TOPIC[0] and mission is None:
            mission = store.deserialize_cdr(raw, msgtype)
        elif topic == "/world/ground_truth":
            m = store.deserialize_cdr(raw, msgtype)
            truth[int(m.step)] = m
        elif topic == "/world/metrics":
            m = store.deserialize_cdr(raw, msgtype)
            metrics[int(m.step)] = m
        elif topic.endswith("/outbox/estimate"):
            estimates.setdefault(int(topic.split("/")[1][3:]), []).append(raw)
    if not truth:
        raise ValueError(f"{path}: no /world/ground_truth messages, cannot draw the map")
    if estimates and mission is None:
        raise ValueError(f"{path}: no {MISSION_TOPIC[0]} message, cannot decode the estimates (estimator parameters)")
    first = truth[min(truth)]
    region = tuple(float(v) for v in first.region)
    records, sets = [], {}
    for k in sorted(metrics):
        rec = metrics_from_msg(metrics[k])
        if k in truth:
            rec["uav_states"] = {str(u.uav_id): [u.position.x, u.position.y, u.position.z, u.heading]
                                 for u in truth[k].uavs}
        records.append(rec)
    if sets_steps == "last":
        sets_steps = {max(metrics)} if metrics else set()
    truth_ids = {int(t.target_id) for t in first.targets}
    detected_at = {}
    stream = None
    for i, raws in sorted(estimates.items()):
        for raw in raws:            # in the order published: each UAV's deltas rebuild its whole state
            m = store.deserialize_cdr(raw, "uav_search_msgs/msg/SharedEstimate")
            k = int(m.step)
            detected_at.setdefault(k, set()).update(int(t.target_id) for t in m.targets)
            try:
                stream = stream or EstimateStream(estimator_of_model(json.loads(mission.uav_model)),
                                                  len(m.unexplored_sets))
                est, whole = stream.receive(i, m)
            except MessageError:
                continue
            if whole and (sets_steps is None or (sets_steps(k) if callable(sets_steps) else k in sets_steps)):
                sets.setdefault(k, {})[i] = {"targets": est.targets,
                                             "unexplored": [shapely.union_all(row) for row in est.unexplored.pieces]}
    known = set()                     # a UAV never drops a target from its list
    for rec in records:
        known |= detected_at.get(rec["step"], set())
        rec["detected_target_ids"] = sorted(known & truth_ids)
    obstacles = np.array([[*o.footprint, o.height] for o in first.obstacles], dtype=float).reshape(-1, 5)
    targets = [(int(t.target_id), float(t.position.x), float(t.position.y)) for t in first.targets]
    search_area = json.loads(mission.uav_model).get("estimator.search_area", "") if mission is not None else ""
    return dict(region=region, obstacles=obstacles, targets=targets, records=records, sets=sets, source=path,
                search_area=search_area)

