"""The atomic estimate's messages: the SharedEstimate a UAV publishes (decoded by
estimation/stream.EstimateStream, which reads the message's fields) and its
readable EstimateSummary. Only the agents build them: the world relays bytes.
"""
import numpy as np

from uav_search_msgs.msg import EstimateSummary, SharedEstimate, TargetEstimate

from uav_search_agent.estimation.estimate_delta import EstimateDelta, full_delta
from uav_search_agent.model.polygons import EMPTY, plain, summary, summary_of
from uav_search_agent.ros.codec import polygon_set_msg, tiled_set_msg
from uav_search_agent.ros.messages import stamped


# --- the atomic estimate ------------------------------------------------------------
def estimate_msg(sender_id, step, estimate, stamp=None, encoder=None):
    """The SharedEstimate of an EstimateDelta (or of a whole Estimate: a full one);
    ``encoder`` (a SetEncoder the caller keeps) saves re-encoding pieces."""
    delta = estimate if isinstance(estimate, EstimateDelta) else full_delta(step, estimate)
    m = SharedEstimate(sender_id=int(sender_id), step=int(step), full=delta.full,
                       base_step=int(step if delta.full else delta.base), state_digest=list(delta.digest))
    target_set = encoder.target_set if encoder is not None else polygon_set_msg
    for j, geom in sorted(delta.targets.items()):
        m.targets.append(TargetEstimate(target_id=int(j), set=target_set(geom)))
    rows = _sent_rows(delta)
    m.unexplored_sets = encoder.messages(rows) if encoder is not None else [tiled_set_msg(row) for row in rows]
    if not delta.full:
        m.pieces = [int(i) for i in delta.index]
    return stamped(m, stamp)


def _sent_rows(delta):
    """(L, T) pieces with the pieces sent in place, the empty set elsewhere."""
    rows = np.full(delta.shape, EMPTY, dtype=object)
    rows.flat[delta.index] = delta.pieces
    return rows


# --- the readable summary -------------------------------------------------------------
def estimate_summary_msg(uav_id, step, estimate, unexplored_area, stamp=None):
    """EstimateSummary of an estimate (targets, unexplored): one line per cone
    and per target; ``unexplored_area`` is phi(Xbar_i), computed by the caller."""
    m = EstimateSummary(uav_id=int(uav_id), step=int(step), unexplored_area=float(unexplored_area),
                        targets_listed=len(estimate.targets))
    for l, row in enumerate(estimate.unexplored.pieces):
        area, n, bounds = summary_of(row)
        m.unexplored_sets.append(f"cone {l + 1}: {area:.1f} m^2, {n} vertices, bounds {plain(bounds)} m")
    for j, geom in sorted(estimate.targets.items()):
        area, _, bounds = summary(geom)
        m.target_sets.append(f"target {j}: {area:.1f} m^2, bounds {plain(bounds)} m")
    return stamped(m, stamp)
