"""``attack``'s insider (attack.py starts it on the mission's domain): UAV LIAR's private key stolen from
the mission keystore and the project's own signing code (ros/signing.py), as an attacker with the code
and one key would. ``python -m uav_search_tools.insider_node ATTACK KEYSTORE LIAR VICTIM RECORDS`` sends until
the world's mission is FINISHED (RECORDS 1: the mission has records, estimator.byzantine_tolerance >= 1):
  direct    "all explored" estimates (no targets, every unexplored set empty), and records when the
            mission has them (estimator.byzantine_tolerance >= 1), signed as LIAR, on /uavVICTIM/inbox/*,
            for LIAR's current and next step as each of its observations arrives
  relay     the same on /uavLIAR/outbox/*: the world relays them as LIAR's (a genuine one comes later)
  mitm      LIAR's outbox remapped to /uavLIAR/mitm/* (attack.py): each estimate and record re-signed
            without its targets, each plan's start state moved MITM_SHIFT m, onto /uavLIAR/outbox/*
  far-plan  plans whose start state is FAR_PLAN m from LIAR's observed pose, on /uavLIAR/outbox/plan
"""
import json
import math
import sys

import numpy as np
import rclpy
from rclpy.executors import SingleThreadedExecutor

from uav_search_agent.estimation.estimate_delta import EstimateDelta, PieceDigests
from uav_search_agent.estimation.stream import estimator_of_model
from uav_search_agent.model.polygons import EMPTY
from uav_search_agent.model.seeker import ConeGeometry
from uav_search_agent.model.tiles import Tiling
from uav_search_agent.protocol.signing import load_signer
from uav_search_agent.ros.estimate_messages import estimate_msg
from uav_search_agent.ros.qos import STEP, latched
from uav_search_agent.ros.signing import signed_bytes_of
from uav_search_msgs.msg import MissionState, Observation, PlannedInputs, SharedEstimate

from .attack import ATTACKS

MITM_SHIFT, FAR_PLAN = 50.0, 200.0          # m


def all_explored(liar, step, shape):
    """The forgery of issue 18: a full estimate of no targets and every piece of the (cones, tiles)
    ``shape`` empty, with the digest of that state (so that every receiver, the monitor too, takes it whole)."""
    pieces = np.full(shape, EMPTY, dtype=object)
    delta = EstimateDelta(step, {}, None, np.arange(pieces.size), pieces.ravel(), PieceDigests().state(pieces), shape)
    return estimate_msg(liar, step, delta)


def moved(start, distance, region):
    """``start`` (a UavState message) moved ``distance`` m toward the region's centre (so it stays in bounds)."""
    cx, cy = (region[0] + region[2]) / 2, (region[1] + region[3]) / 2
    dx, dy = cx - start.position.x, cy - start.position.y
    norm = math.hypot(dx, dy) or 1.0
    start.position.x += distance * dx / norm
    start.position.y += distance * dy / norm
    return start


class Insider:
    def __init__(self, node, attack, signer, victim, records):
        self.node, self.attack, self.signer, self.liar = node, attack, signer, signer.sender_id
        self.records = records
        self.victim, self.region, self.shape, self.finished, self.horizon = victim, None, None, False, None
        self.pubs = {}
        for topic, cls in self.topics():       # at once: the world starts once each outbox has a publisher
            self.pubs[topic] = node.create_publisher(cls, topic, STEP)
        node.create_subscription(MissionState, "/world/mission", self.on_mission, latched())
        if attack in ("direct", "relay", "far-plan"):
            node.create_subscription(Observation, f"/uav{self.liar}/observation", self.on_observation, STEP)
        if attack == "far-plan":
            node.create_subscription(PlannedInputs, f"/uav{self.liar}/outbox/plan", self.on_plan, STEP)
        if attack == "mitm":
            for topic, cls in (("estimate", SharedEstimate), ("plan", PlannedInputs), ("clears", SharedEstimate)):
                node.create_subscription(cls, f"/uav{self.liar}/mitm/{topic}",
                                         lambda m, topic=topic: self.relayed(topic, m), STEP)

    def topics(self):
        """(topic, type) of what this attack publishes."""
        if self.attack == "far-plan":
            return [(f"/uav{self.liar}/outbox/plan", PlannedInputs)]
        box = f"/uav{self.victim}/inbox" if self.attack == "direct" else f"/uav{self.liar}/outbox"
        out = [(f"{box}/estimate", SharedEstimate)] + ([(f"{box}/clears", SharedEstimate)] if self.records else [])
        return out + ([(f"{box}/plan", PlannedInputs)] if self.attack == "mitm" else [])

    def publish(self, topic, msg, kind):
        self.pubs[topic].publish(signed_bytes_of(msg, kind, msg.step, self.signer))

    def on_mission(self, m):
        self.region, self.finished = list(m.region), m.state == MissionState.FINISHED
        estimator = estimator_of_model(json.loads(m.uav_model))
        self.shape = (len(ConeGeometry().cones), len(Tiling(estimator.region, estimator.tile_size)))

    def on_observation(self, obs):
        k = int(obs.step)
        if self.attack == "far-plan":
            return self.far_plan(obs)
        if self.shape is None:
            return
        inbox = f"/uav{self.victim}/inbox" if self.attack == "direct" else f"/uav{self.liar}/outbox"
        for step in ((k, k + 1) if self.attack == "direct" else (k,)):   # the world takes only its current step
            self.publish(f"{inbox}/estimate", all_explored(self.liar, step, self.shape), "estimate")
            if self.records:
                self.publish(f"{inbox}/clears", all_explored(self.liar, step, self.shape), "record")

    def on_plan(self, plan):
        if self.horizon is None and plan.uav_id == self.liar:
            self.horizon = len(plan.inputs)       # a genuine plan's length, seen before the first forgery

    def far_plan(self, obs):
        if self.horizon is None or self.region is None:
            return
        plan = PlannedInputs(uav_id=self.liar, step=obs.step, start_state=moved(obs.state, FAR_PLAN, self.region),
                             inputs=[0.0] * self.horizon)
        plan.start_state.step = obs.step
        self.publish(f"/uav{self.liar}/outbox/plan", plan, "plan")

    def relayed(self, topic, m):
        """The man in the middle: LIAR's own message, altered and re-signed with its key."""
        if topic == "plan":
            if self.region is not None:
                moved(m.start_state, MITM_SHIFT, self.region)
            return self.publish(f"/uav{self.liar}/outbox/plan", m, "plan")
        m.targets = []
        self.publish(f"/uav{self.liar}/outbox/{topic}", m, "estimate" if topic == "estimate" else "record")


def main(argv=None):
    attack, keystore, liar, victim, records = (argv or sys.argv[1:])[:5]
    if attack not in ATTACKS:
        print(f"insider_node: attack must be one of {ATTACKS}, got {attack!r}", file=sys.stderr)
        return 2
    rclpy.init()
    node = rclpy.create_node("insider")
    insider = Insider(node, attack, load_signer(keystore, int(liar)), int(victim), records == "1")
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    try:
        while not insider.finished:
            ex.spin_once(timeout_sec=0.1)
    except KeyboardInterrupt:
        pass
    return 0


if __name__ == "__main__":
    sys.exit(main())
