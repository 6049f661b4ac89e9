"""The world node's parameters, ROS-free: the node's own (``WorldNodeParams``),
the scenario's, the world's and the UAV model's, each described once.

Defaults live in the dataclasses only; ``DOCS`` says what each dotted name
means and which values it takes (ros.params makes the descriptors, every
``validate()`` checks the same ranges). The scenario's region and altitude
are the UAV model's (estimator.region, estimator.search_area, dynamics.altitude), not
parameters.
"""
from dataclasses import dataclass, replace

from uav_search_agent.parameters import BOUNDS_DOCS, MODEL_DOCS, require_keystore
from uav_search_agent.params_io import Doc, check_ranges

from .step_loop import MODES


@dataclass(frozen=True)
class WorldNodeParams:
    seed: int = 1
    scenario_file: str = ""
    duration: float = 600.0
    mode: str = "lockstep"
    control_timeout: float = 5.0
    start_timeout: float = 60.0
    output_dir: str = ""
    publish_truth: bool = True
    extra_subscribers: int = 0
    sets_steps: tuple = (-1,)
    keystore: str = ""
    stop_when_certified: bool = False
    metrics_wait: float = 30.0

    def validate(self):
        in_range(self)
        if self.mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {self.mode!r}")
        require_keystore(self.keystore)
        return self


DOCS = {
    "seed": Doc("scenario seed: obstacles, targets, UAV starts and noise", "", 0, 2**31 - 1),
    "scenario_file": Doc("a scenario YAML (Scenario.save) instead of the seed; '' for none", ""),
    "duration": Doc("simulated mission length", "s", 0.001, 1e6),
    "mode": Doc("lockstep (deterministic, waits for every UAV) or realtime (period T of wall time)", ""),
    "control_timeout": Doc("longest wait for a UAV's control, plan and estimate in a step; a UAV whose control is "
                           "still missing then is lost-link and no longer waited for", "s", 0.001, 3600.0),
    "start_timeout": Doc("longest wait for every agent to appear on the graph", "s", 0.001, 3600.0),
    "output_dir": Doc("where to write scenario.yaml, metrics.jsonl, sets.jsonl and summary.json; '' for nowhere", ""),
    "publish_truth": Doc("publish /world/ground_truth every step (monitors only)", ""),
    "extra_subscribers": Doc("subscribers besides the agents every topic waits for before step 0 (1 with a "
                             "recorder)", "", 0, 100),
    "sets_steps": Doc("steps whose shared sets go to sets.jsonl (figures, verify); -1 is the last step", "",
                      -1, 2**62),
    "keystore": Doc("the mission's keystore folder (`./uavs keys create`): the world's private key (id 0), the "
                    "fleet's public keys and the mission id; the node refuses to start without it", ""),
    "stop_when_certified": Doc("end the mission (completed) at its first certified step: every UAV measured and "
                               "every UAV's phi(Xbar_i) <= 0.1% of X_T (truth.py); each step is then measured "
                               "before the next begins", ""),
    "metrics_wait": Doc("longest wait at the end for the metrics of the steps flown (on a signal: at most 2 s); a "
                        "step still unmeasured then makes the mission incomplete and failed", "s", 0.0, 3600.0),
    "link.loss": Doc("relay fault model: probability that a copy to one receiver is lost", "", 0.0, 0.999999),
    "link.max_delay": Doc("relay fault model: each copy is delivered 0..this many steps late", "steps", 0, 1000),
    "link.duplication": Doc("relay fault model: probability that a copy is delivered twice", "", 0.0, 0.999999),
    "link.reorder": Doc("relay fault model: delayed copies may overtake each other (false: FIFO per link)", ""),
    "link.seed": Doc("relay fault model: seed of the per-link draws", "", 0, 2**31 - 1),
    **BOUNDS_DOCS,
    "scenario.region": Doc("X_T's bounding box: [min_x, min_y, max_x, max_y]", "m", derived="estimator.region"),
    "scenario.search_area": Doc("X_T as WKT ('' = the region box): obstacle centres, targets and UAV starts lie "
                                "inside it", "m", derived="estimator.search_area"),
    "scenario.altitude": Doc("UAV flight altitude", "m", derived="dynamics.altitude"),
    "scenario.obstacle_count": Doc("number of box obstacles", "", 0, 1000),
    "scenario.obstacle_side": Doc("[lo, hi] of the boxes' footprint sides, uniform", "m", 0.1, 10000.0),
    "scenario.obstacle_height": Doc("[lo, hi] of the boxes' heights, uniform", "m", 0.1, 10000.0),
    "scenario.obstacle_spacing": Doc("least distance between two boxes", "m", 0.0, 10000.0),
    "scenario.target_count": Doc("number of targets", "", 0, 1000),
    "scenario.target_max_obstacle_distance": Doc("largest distance of a target from its nearest box", "m",
                                                 0.0, 1e6),
    "scenario.uav_count": Doc("number of UAVs, ids 1..N", "", 1, 1000),
    "scenario.uav_start_region": Doc("[min_x, min_y, max_x, max_y] of the UAVs' start positions", "m", -1e6, 1e6),
    "scenario.max_draws": Doc("draws the generator may make before it gives up", "", 1, 10**9),
    "world.comm_range": Doc("d^c of eq. (6): UAVs farther apart do not communicate", "m", 0.0, 1e6),
    "world.comm_blocked_by_obstacles": Doc("a box between two UAVs cuts their link", ""),
    **MODEL_DOCS,
}


def in_range(params, prefix=""):
    """``params`` if every field lies in its Doc's range (DOCS), else ValueError naming it."""
    return check_ranges(params, DOCS, prefix)


def on_uav_model(params, model):
    """``params`` (ScenarioParams) on the UAV model's region X_T (box and area) and altitude."""
    return replace(params, region=tuple(model.estimator.region), search_area=model.estimator.search_area,
                   altitude=model.dynamics.altitude).validate()


def mission_world(p, scenario_params, world_params, model, bounds):
    """The scenario (from p.scenario_file, or generated from p.seed on the UAV
    model's region and altitude) and its World, refusing what would break the
    guarantee or reject honest messages: a scenario file of another region, area or
    altitude than the UAV model's or with targets outside X_T, bounds below the
    scenario's targets."""
    from .scenario import Scenario, generate
    from .world import World
    if p.scenario_file:
        scenario = Scenario.load(p.scenario_file)
        want = on_uav_model(scenario.params, model)
        for name, model_name in (("region", "estimator.region"), ("search_area", "estimator.search_area"),
                                 ("altitude", "dynamics.altitude")):
            if getattr(scenario.params, name) != getattr(want, name):
                raise ValueError(f"{p.scenario_file}: the scenario's {name} {getattr(scenario.params, name)!r} is "
                                 f"not the UAV model's {getattr(want, name)!r} ({model_name})")
    else:
        scenario = generate(p.seed, on_uav_model(scenario_params, model), model.seeker)
    if len(scenario.targets) > bounds.max_targets or any(t.target_id > bounds.max_target_id for t in scenario.targets):
        raise ValueError("bounds.max_targets or bounds.max_target_id is below the scenario's targets")
    if model.estimator.byzantine_tolerance and any(t.target_id > bounds.max_targets for t in scenario.targets):
        raise ValueError("with estimator.byzantine_tolerance >= 1 target ids must be 1..bounds.max_targets "
                         "(records listing others are refused: agent.record_bounds)")
    outside = _targets_outside(scenario)
    if outside:
        raise ValueError(f"targets {outside} of the scenario lie outside X_T (estimator.search_area or region)")
    return scenario, World(scenario, world_params, model.seeker, model.dynamics, model.estimator.noise_bound)


def _targets_outside(scenario):
    """Ids of the scenario's targets not in X_T (every target must be: Sec. II)."""
    import shapely
    area = scenario.params.area()
    return [t.target_id for t in scenario.targets if not area.covers(shapely.Point(t.x, t.y))]
