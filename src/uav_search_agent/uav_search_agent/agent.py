"""One UAV's search agent, ROS-free: estimator + planner behind one object.

Per step: observe -> share estimate (a delta, estimate_delta.py) -> fuse
neighbours' estimates -> plan. When each happens is the step protocol,
agent_step.AgentStep, which the ROS node, the in-process runner and the tests drive.
"""
from dataclasses import dataclass, field, replace

from uav_search_agent.model.cones import paper_cones
from uav_search_agent.planning import PLANNERS, make_planner
from uav_search_agent.planning.cover import CoverParams
from uav_search_agent.model.dynamics import DynamicsParams
from uav_search_agent.estimation.corroboration import CorroboratedEstimator
from uav_search_agent.estimation.estimate_delta import DeltaSender, PieceDigests, SharingParams
from uav_search_agent.estimation.estimator import EstimatorParams, SetMembershipEstimator
from uav_search_agent.estimation.stream import EstimateStream
from uav_search_agent.evidence import Evidence
from uav_search_agent.planning.mpc import MpcParams
from uav_search_agent.planning.tracker import TrackingParams
from uav_search_agent.model.seeker import ConeGeometry, SeekerParams
from uav_search_agent.protocol.message_bounds import MessageBounds


@dataclass(frozen=True)
class AgentParams:
    seeker: SeekerParams = field(default_factory=SeekerParams)
    dynamics: DynamicsParams = field(default_factory=DynamicsParams)
    estimator: EstimatorParams = field(default_factory=EstimatorParams)
    mpc: MpcParams = field(default_factory=MpcParams)
    tracking: TrackingParams = field(default_factory=TrackingParams)
    cover: CoverParams = field(default_factory=CoverParams)
    sharing: SharingParams = field(default_factory=SharingParams)
    planner: str = "mpc"

    def validate(self):
        self.seeker.validate()
        self.dynamics.validate()
        self.estimator.validate()
        self.mpc.validate()
        self.tracking.validate()
        self.cover.validate()
        self.sharing.validate()
        if self.planner not in PLANNERS:
            raise ValueError(f"planner must be one of {PLANNERS}, got {self.planner!r}")
        return self


def record_bounds(bounds):
    """The bounds a record is admitted under (f >= 1): target ids 1..max_targets. Every
    target's id is (the world refuses other scenarios at f >= 1) and an honest record
    lists only its author's detections, so no true target is refused; an honest UAV
    adopts every id a record lists (corroboration.py), and with ids up to max_targets
    its own estimate never lists more than max_targets (a liar's invented ids above
    it would push it past the bound, and every receiver would reject it)."""
    return replace(bounds, max_target_id=min(bounds.max_target_id, bounds.max_targets))


class Agent:
    def __init__(self, uav_id, params=AgentParams(), fleet=(), cones=None, bounds=MessageBounds(), library=None):
        """fleet: all UAV ids (the lawnmower and the cover planner split the work among them);
        bounds: what the estimates it hears are held to; library: the planning.raster.TemplateLibrary
        its planner shares with the other agents of the process (none: its own)."""
        self.uav_id = uav_id
        self.params = params.validate()
        self.geometry = ConeGeometry(cones if cones is not None else paper_cones())
        ids = sorted(fleet) or [uav_id]
        self.fleet = frozenset(ids)
        self.byzantine_tolerance = params.estimator.byzantine_tolerance
        if self.byzantine_tolerance:
            self.estimator = CorroboratedEstimator(self.cone_count, params.estimator, uav_id, ids)
        else:
            self.estimator = SetMembershipEstimator(self.cone_count, params.estimator)
        self.planner = make_planner(params.planner, params, self.geometry, self.planning_sets(),
                                    ids.index(uav_id), len(ids), library, ids)
        self.state = None
        self.evidence = Evidence(uav_id, params.dynamics)    # what the others signed that proves a lie
        self.sender, self.stream = self._estimate_channel(params, bounds)
        self.record_sender, self.record_stream = (self._estimate_channel(params, record_bounds(bounds))
                                                  if self.byzantine_tolerance else (None, None))

    def _estimate_channel(self, params, bounds):
        """(DeltaSender, EstimateStream) sharing one PieceDigests: estimates, or records."""
        digests = PieceDigests()
        return (DeltaSender(params.sharing, digests),
                EstimateStream(params.estimator, self.cone_count, bounds, self.estimator.tiling, digests))

    def planning_sets(self):
        """The planners' unexplored sets: Xbar_i, or with f >= 1 what this UAV's own
        flying would still clear (corroboration.py: Xbar_{i,l} cap Ybar_{i,l})."""
        return self.estimator.planning_sets if self.byzantine_tolerance else self.estimator.unexplored

    @property
    def cone_count(self):
        return len(self.geometry.cones)

    def observe(self, state, detections):
        """Own measurement at this step: state x^u_{i,k}, detections {j: y}."""
        self.state = state
        fov, fov_parts = self.geometry.cone_footprints(state, self.params.seeker)
        self.estimator.update(fov, fov_parts, detections)

    def estimate(self):
        return self.estimator.snapshot()

    def share(self, step, neighbours):
        """The EstimateDelta to broadcast at ``step`` to the UAVs in range (estimate_delta)."""
        return self.sender.share(step, self.estimator.snapshot(), neighbours)

    def share_record(self, step, receivers):
        """The EstimateDelta of this UAV's own-only record for ``receivers`` (f >= 1), or None (f = 0)."""
        if not self.byzantine_tolerance:
            return None
        return self.record_sender.share(step, self.estimator.record(), receivers)

    def receive_record(self, author, delta):
        """Author ``author``'s record delta: applied to its mirror in ``record_stream`` and
        fused into that author's sets; ignored for this UAV's own id, an author not in
        the fleet, or f = 0."""
        if not self.byzantine_tolerance or author == self.uav_id or author not in self.fleet:
            return
        self.estimator.fuse_record(author, self.record_stream.apply(author, delta)[0])

    def receive(self, sender, delta):
        """The estimate to fuse of a neighbour's EstimateDelta (its whole state, or over a gap the pieces sent)."""
        return self.stream.apply(sender, delta)[0]

    def fuse(self, estimate):
        self.estimator.fuse(estimate)

    def prepare(self):
        """Work of the next ``plan`` that needs neither the neighbours' estimates
        nor their plans (the SM-MPC's candidate tree), done while waiting for them."""
        self.planner.prepare(self.state)

    def hear(self, sender, step, claims):
        """The tasks.Claims in a neighbour's plan, whatever its step."""
        self.planner.hear(sender, step, claims)

    def in_range(self, step, neighbours):
        """Step ``step`` begins with the UAVs ``neighbours`` in range (the observation's)."""
        self.planner.in_range(step, neighbours)

    def claims(self):
        """The tasks.Claims sent with this UAV's plan."""
        return self.planner.claims()

    def plan(self, neighbour_plans=()):
        """u_{i,k:k+h-1} given the plans [(start_state, inputs)] of lower-id neighbours."""
        return self.planner.plan(self.state, self.planning_sets(), neighbour_plans)
