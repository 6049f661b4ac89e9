"""Checks against the ground truth: the invariant of DESIGN.md, Fig. 5 metrics
and the certificate.

Only monitors, tests and the runner use this; agents never see it. The
certificate is what a user can know without ground truth: the fleet is
certified at step k when every UAV's phi(Xbar_i) is at most CERTIFY_FRACTION
of X_T (then, up to that area, every target is in every UAV's list);
the exact certificate, phi(Xbar_i) = 0 for every UAV, is reported beside it.
"""
from dataclasses import dataclass

import numpy as np
import shapely

from uav_search_agent.model.area import search_area

CERTIFY_FRACTION = 0.001              # of the area of X_T: the time-to-certify threshold
CHECKPOINTS = (150.0, 300.0, 600.0)   # s: phi(Xbar) reported at these times


@dataclass
class Violation:
    uav_id: int
    target_id: int
    reason: str


def invariant_violations(uav_id, estimate, targets):
    """For every true target t: t in L_i and x_t in X_{i,t}, or x_t in
    Xbar_{i,l} for every cone l satisfying (10) at x_t."""
    out = []
    for t in targets:
        pt = shapely.Point(t.x, t.y)
        if t.target_id in estimate.targets:
            if not estimate.targets[t.target_id].covers(pt):
                out.append(Violation(uav_id, t.target_id, "target listed but outside its set estimate"))
            continue
        covered = estimate.unexplored.covering_cones(t.x, t.y)
        missing = [l + 1 for l, ok in enumerate(t.detectable_cones) if ok and not covered[l]]
        if missing:
            out.append(Violation(uav_id, t.target_id, f"unlisted target outside Xbar_l for cones {missing}"))
    return out


def fig5_metrics(estimates, caches=None, low=(0, 1, 2, 3), high=(4, 5, 6, 7)):
    """Means over UAVs of phi(Xbar), phi(Xbar_l), the cone groups, phi(X) and Phi, Sec. VI.

    caches: one dict per UAV kept by the caller between steps, plus the dict
    ``caches[0]["shared"]`` common to all (see TiledSets.union_area)."""
    caches = caches if caches is not None else [None] * len(estimates)
    shared = caches[0].setdefault("shared", {}) if caches and caches[0] is not None else None
    per_cone = np.array([e.unexplored.areas() for e in estimates])
    cone_count = per_cone.shape[1]
    union = [e.unexplored.union_area(c, shared) for e, c in zip(estimates, caches)]
    target_sets = [_target_set_area(e, c) for e, c in zip(estimates, caches)]
    phi = [sum(x.area for x in e.targets.values()) + per_cone[i].sum() / cone_count
           for i, e in enumerate(estimates)]
    mean_cone = per_cone.mean(axis=0)
    low = [l for l in low if l < cone_count]
    high = [l for l in high if l < cone_count]
    return {
        "unexplored_area": float(np.mean(union)),
        "unexplored_area_max": float(np.max(union)) if union else 0.0,
        "unexplored_area_per_cone": [float(v) for v in mean_cone],
        "unexplored_area_low_cones": float(mean_cone[low].mean()) if low else 0.0,
        "unexplored_area_high_cones": float(mean_cone[high].mean()) if high else 0.0,
        "target_set_area": float(np.mean(target_sets)),
        "uncertainty": float(np.mean(phi)),
    }


def _target_set_area(estimate, cache=None):
    """phi(union_j X_{i,j}); remembered in ``cache`` while the same set objects are listed."""
    sets = tuple(estimate.targets.values())
    known = cache.get("target_sets") if cache is not None else None
    if known is not None and len(known) == len(sets) and all(a is b for a, b in zip(known, sets)):
        return cache["target_set_area"]
    area = shapely.union_all(list(sets)).area if sets else 0.0
    if cache is not None:
        cache["target_sets"], cache["target_set_area"] = sets, area
    return area


def step_metrics(k, period, estimates, ids, targets, check_invariant=True, caches=None, states=None, threshold=0.0):
    """The per-step record shared by the in-process runner and the world node.
    ``threshold``: the certificate's, m^2 (certify_threshold; 0: the exact one).
    ``states``: each UAV's state at step k, kept as [x, y, z, heading] for
    the tracks of the map figure and the animation."""
    rec = {"step": k, "time": k * period}
    rec.update(fig5_metrics(estimates, caches))
    rec["certified"] = bool(estimates) and rec["unexplored_area_max"] <= threshold
    known = set()
    for e in estimates:
        known |= set(e.targets)
    rec["targets_detected"] = len(known & {t.target_id for t in targets})
    rec["detected_target_ids"] = sorted(known & {t.target_id for t in targets})
    rec["targets_known_by_all"] = min(len(set(e.targets)) for e in estimates) if estimates else 0
    by_uav = {str(i): len(invariant_violations(i, e, targets)) for i, e in zip(ids, estimates)} if check_invariant else {}
    rec["invariant_violations"] = sum(by_uav.values())
    rec["invariant_violations_by_uav"] = by_uav
    if states is not None:
        rec["uav_states"] = {str(i): [s.x, s.y, s.z, s.heading] for i, s in sorted(states.items())}
    return rec


def certify_threshold(params):
    """CERTIFY_FRACTION of the area of X_T, m^2; ``params``: the ScenarioParams
    (or EstimatorParams) naming X_T (region, search_area)."""
    return CERTIFY_FRACTION * search_area(params).area


def time_to_certify(records, threshold):
    """(first time every UAV's phi(Xbar_i) <= threshold, first time all are 0), None if never."""
    def first(limit):
        return next((r["time"] for r in records if r["unexplored_area_max"] <= limit), None)
    return first(threshold), first(0.0)


def area_at(records, t, period):
    """Mean phi(Xbar) at time t: of the record at t, or of the last record if the mission
    lasted until t (records at 0 .. D - T for a mission of D s); None if it ended before,
    unless it ended certified: then the last value, an upper bound (the sets only shrink)."""
    for r in records:
        if r["time"] >= t - 1e-9:
            return r["unexplored_area"]
    if records and (records[-1]["time"] + period >= t - 1e-9 or records[-1].get("certified")):
        return records[-1]["unexplored_area"]
    return None


def violations_by_uav(records):
    """{uav id: invariant violations summed over ``records``}, every UAV measured."""
    out = {}
    for r in records:
        for i, n in r.get("invariant_violations_by_uav", {}).items():
            out[i] = out.get(i, 0) + n
    return dict(sorted(out.items(), key=lambda item: int(item[0])))


def honest_violations(by_uav, liars):
    """The violations of every UAV not in ``liars`` (the declared liar set of an insider
    run, tools insider.py): the goal "0 violations for every honest UAV" as a number."""
    return sum(n for i, n in by_uav.items() if int(i) not in set(liars))


def summarize(records, scenario, wall, period):
    """Mission summary: detection times, the certificate, area left, compute time."""
    n_targets = len(scenario.targets)
    threshold = certify_threshold(scenario.params)
    certify, certify_exact = time_to_certify(records, threshold)

    by_uav = violations_by_uav(records)

    def first(pred):
        return next((r["time"] for r in records if pred(r)), None)

    return {
        "seed": scenario.seed,
        "steps": len(records),
        "simulated_time": len(records) * period,
        "targets": n_targets,
        "targets_detected": records[-1]["targets_detected"] if records else 0,
        "time_all_detected": first(lambda r: r["targets_detected"] == n_targets),
        "time_all_known_by_all": first(lambda r: r["targets_known_by_all"] == n_targets),
        "time_unexplored_empty": first(lambda r: r["unexplored_area"] <= 0.0),
        "certify_threshold_m2": threshold,
        "time_to_certify": certify,
        "time_to_certify_exact": certify_exact,
        "unexplored_area_at": {f"{t:g}": area_at(records, t, period) for t in CHECKPOINTS},
        "unexplored_area_end": records[-1]["unexplored_area"] if records else None,
        "invariant_violations": sum(r["invariant_violations"] for r in records),
        "invariant_violations_by_uav": by_uav,
        "compute_time": wall,
        "real_time_factor": (len(records) * period / wall) if wall > 0 else None,
    }
