"""The agent node's parameters, ROS-free: the node's own (``AgentNodeParams``)
and the model's (``AgentParams``), each described once with its range.

Defaults live in the dataclasses only; the DOCS tables say what each dotted
name means and which values it takes, and every dataclass's ``validate()``
checks its values against the same Doc (params_io.check_ranges), so that a
value the descriptor offers is one the node accepts. ros.params turns both
into ROS parameter declarations with descriptors; docs/parameters.md lists
the same names.
"""
from dataclasses import dataclass
import math

from uav_search_agent.params_io import Doc, check_ranges

PI = math.pi


@dataclass(frozen=True)
class AgentNodeParams:
    uav_id: int = 1
    fleet: tuple = (1, 2, 3, 4)
    wait_timeout: float = 2.0
    world_silence_timeout: float = 10.0
    extra_subscribers: int = 0
    keystore: str = ""
    stats_file: str = ""

    def validate(self):
        in_range(self)
        if not self.fleet or len(set(self.fleet)) != len(self.fleet):
            raise ValueError(f"fleet must list distinct UAV ids, got {list(self.fleet)}")
        if self.uav_id not in self.fleet:
            raise ValueError(f"uav_id {self.uav_id} is not in fleet {list(self.fleet)}")
        require_keystore(self.keystore)
        return self


def in_range(params, prefix=""):
    """``params`` if every field lies in its Doc's range (AGENT_DOCS), else ValueError naming it."""
    return check_ranges(params, AGENT_DOCS, prefix)


def require_keystore(path):
    if not path:
        raise ValueError("keystore is not set: create one with `./uavs keys create --out keys --uavs 4` "
                         "and pass -p keystore:=keys (docs/security.md)")


# The UAV model: the world and every agent load these from the same file (the
# shared /** block of config/mission.yaml) and the agent checks the world's.
MODEL_DOCS = {
    "seeker.depression": Doc("seeker axis below the longitudinal axis (3pi/8 in the paper); more than half of "
                             "any aperture_elevation, so that every edge of the pyramid looks down", "rad",
                             0.76, PI - 0.76),
    "seeker.aperture_azimuth": Doc("full aperture of the seeker pyramid in azimuth (eq. 2)", "rad", 0.01, PI - 0.01),
    "seeker.aperture_elevation": Doc("full aperture of the seeker pyramid in elevation (eq. 2)", "rad", 0.01, 1.5),
    "dynamics.period": Doc("T = T^c: control, measurement and communication period", "s", 0.01, 10.0),
    "dynamics.altitude": Doc("z, the flight altitude of every UAV (eq. 28 flies level); the scenario's altitude "
                             "and bounds.altitude are this", "m", 20.0, 10000.0),
    "dynamics.speed": Doc("V^u, the constant airspeed of eq. (28)", "m/s", 0.1, 100.0),
    "dynamics.substeps": Doc("integration sub-steps per period", "", 1, 1000),
    "dynamics.yaw_rate_bound": Doc("bound on abs(r) (0.3 rad/s: minimum turn radius 55 m at 16.6 m/s)", "rad/s",
                                   0.001, 10.0),
    "dynamics.input_bound": Doc("bound on abs(u), the yaw-rate derivative's rate", "rad/s^2", 0.001, 10.0),
    "estimator.region": Doc("X_T on the ground: [min_x, min_y, max_x, max_y]; the world's scenario searches "
                            "this region", "m", -1e6, 1e6),
    "estimator.search_area": Doc("X_T as a WKT polygon or multipolygon, holes allowed, in the local ENU frame inside "
                                 "estimator.region, at most 10,000 vertices (model/area.py); empty: the region box",
                                 "m"),
    "estimator.noise_bound": Doc("[w_i] half-widths [w1, w2] of the measurement noise (eq. 5); every Detection.box "
                                 "must be the measurement +- this", "m", 0.0, 1000.0),
    "estimator.tile_size": Doc("storage tiling of the unexplored sets (exact, a speed setting)", "m", 1.0, 10000.0),
    "estimator.max_vertices": Doc("vertices per piece before the outer simplification", "", 16, 100000),
    "estimator.simplify_tolerance": Doc("outer simplification tolerance (a piece grows by at most 5x this: the 2x buffer's mitre corners reach 4x)", "m",
                                        1e-6, 10.0),
    "estimator.byzantine_tolerance": Doc("f, the UAVs that may lie with their own keys: ground counts as explored "
                                         "for cone l only where f + 1 UAVs' own clears cover it, a target set is the "
                                         "union of its leave-f-out intersections (docs/model.md, Byzantine "
                                         "tolerance); 0: every estimate is fused as the paper does", "UAVs", 0, 3),
}

# Bounds on every field of an inbound message (message_bounds.MessageBounds), world and agents.
BOUNDS_DOCS = {
    "bounds.max_message_bytes": Doc("largest serialized message accepted", "bytes", 1, 2**31 - 1),
    "bounds.max_targets": Doc("most targets listed in one estimate or observation", "", 1, 100000),
    "bounds.max_target_id": Doc("target ids are 1..this", "", 1, 2**31 - 1),
    "bounds.max_set_vertices": Doc("most vertices of one polygon set", "", 1, 10**7),
    "bounds.max_inputs": Doc("most inputs in one plan (the cover planner shares 64)", "", 1, 1000),
    "bounds.max_tasks": Doc("task ids in a plan's claims are 0..this - 1, at most this many", "", 1, 100000),
    "bounds.max_uavs": Doc("most UAVs a plan's news lists (their ids are 0..this - 1)", "", 1, 100000),
    "bounds.max_step": Doc("step numbers are 0..this", "", 1, 2**62),
    "bounds.altitude": Doc("the flight altitude of every state", "m", derived="dynamics.altitude"),
    "bounds.altitude_tolerance": Doc("largest abs(z - altitude) of a state (below the lowest altitude, 20 m)", "m", 0.0, 19.0),
    "bounds.max_flight_path_angle": Doc("largest abs(flight path angle) of a state", "rad", 0.0, 1.57),
    "bounds.max_abs_heading": Doc("largest abs(heading) of a state (at least pi: headings are wrapped to "
                                  "[-pi, pi])", "rad", PI, 1e3),
    "bounds.max_abs_position": Doc("largest abs(x), abs(y) of a state", "m", 0.0, 1e9),
    "bounds.tolerance": Doc("slack on the input and yaw-rate bounds", "", 0.0, 1.0),
    "bounds.max_per_step": Doc("signature checks per step for each sender on each topic; more are dropped "
                               "unverified until the next step (genuine traffic needs 1-2; keep it above "
                               "link.max_delay + 2)", "messages", 1, 10**6),
    "bounds.late_steps": Doc("oldest estimate admitted, in steps behind the receiver's; older ones are dropped "
                             "before decoding (keep it at least link.max_delay)", "steps", 0, 10**7),
}

AGENT_DOCS = {
    "uav_id": Doc("this UAV's id; its topics are under /uav<id>", "", 1, 10000),
    "fleet": Doc("every UAV id of the mission (the lawnmower splits the region among them)", "", 1, 10000),
    "wait_timeout": Doc("longest wait in a step for the neighbours' estimates and plans; keep it below the "
                        "world's control_timeout, so that a silent neighbour does not cost this UAV its control",
                        "s", 0.01, 3600.0),
    "world_silence_timeout": Doc("the agent leaves (exit 1, one line) after this long without a new observation "
                                 "or a newer heartbeat (the world's MissionState, every second), or before its first "
                                 "observation without a world on the graph; keep it above 1 s", "s", 1.0, 3600.0),
    "extra_subscribers": Doc("subscribers besides the world each output waits for before the first step "
                             "(1 with a recorder)", "", 0, 100),
    "keystore": Doc("the mission's keystore folder (`./uavs keys create`): this UAV's private key, the fleet's "
                    "public keys and the mission id; the node refuses to start without it", ""),
    "stats_file": Doc("where to write this agent's step phases, estimate gaps, rejections, CPU time and peak "
                      "RSS (JSON) when it exits; '' for nowhere", ""),
    **BOUNDS_DOCS,
    "planner": Doc("the planner: mpc (the paper's SM-MPC, Sec. V), lawnmower (the survey baseline) or cover "
                   "(the certifying planner)", ""),
    **MODEL_DOCS,
    "mpc.horizon": Doc("h, the prediction horizon in steps", "", 1, 6),
    "mpc.input_levels": Doc("U_k as fractions of the input bound, the same at every step", "", -1.0, 1.0),
    "mpc.alpha1": Doc("alpha_1 of the score (27): weight of the distance to x*_l", "", 0.0, 1000.0),
    "mpc.alpha2": Doc("alpha_2 of the score (27): weight of the new area", "", 0.0, 1000.0),
    "mpc.lam": Doc("lambda of the score (27)", "m", 0.0, 10000.0),
    "mpc.cell": Doc("raster cell of the score (the score only steers; the estimator is exact)", "m", 0.1, 50.0),
    "mpc.heading_bins": Doc("footprint templates per full turn", "", 8, 36000),
    "tracking.margin": Doc("the lanes' tracking margin, taken off their swath and added to their ends "
                           "(lawnmower and cover)", "m", 0.0, 1000.0),
    "tracking.turn_radius": Doc("Dubins radius of the turns and approaches (>= V / yaw_rate_bound = 55 m)", "m",
                                1.0, 10000.0),
    "tracking.lead_in": Doc("straight flight before a lane or pass starts", "m", 0.0, 10000.0),
    "tracking.lookahead": Doc("pure-pursuit look-ahead distance (also flown past a lane's or pass's end)", "m",
                              0.1, 10000.0),
    "tracking.rate_gain": Doc("input per rad/s of yaw-rate error", "1/s", 0.001, 100.0),
    "cover.cell": Doc("raster of the Xbar_l used to score passes", "m", 1.0, 25.0),
    "cover.recheck_steps": Doc("re-decide every so many steps", "", 1, 100000),
    "cover.refly_share": Doc("once its share is flown, fly it again (as the lawnmower)", ""),
    "cover.claim_plans": Doc("discount what lower-id neighbours' plans will see (docs/model.md)", ""),
    "cover.end_margin": Doc("added at both ends of a pass (raster rounding)", "m", 0.0, 1000.0),
    "cover.lookahead_candidates": Doc("passes ranked with their best successor", "", 1, 1000),
    "cover.plan_steps": Doc("inputs in the shared plan (at most bounds.max_inputs)", "", 2, 64),
    "sharing.full_every": Doc("a full estimate at least every so many steps (else only the pieces changed since "
                              "the neighbours last heard: docs/model.md, delta estimates); 1: always full", "steps",
                              1, 100000),
    "cover.claim_lease": Doc("a UAV's task claims lapse after this long in range without a plan from it "
                             "(lost-link; docs/model.md, Cover)", "s", 0.5, 3600.0),
    "cover.claim_timeout": Doc("a UAV's task claims are stale after this long without news of a plan of it "
                               "(heard, or relayed by the others): a UAV takes them when idle, or when it has fewer "
                               "lanes left and most of the others are heard from (docs/model.md, Cover)", "s", 1.0, 36000.0),
    "cover.residue_value": Doc("a lane that would clear fewer (cone, cell) pairs is a residue, not work: it does not "
                               "count in the loads that balance the lanes, nor is it taken from a stale claimer by a "
                               "busy UAV (docs/model.md, Cover); 0: every lane with value is work", "", 0, 10 ** 9),
    "cover.straight_tolerance": Doc("a neighbour this straight (rad and rad/s) is on a pass", "", 0.0001, 1.0),
}
