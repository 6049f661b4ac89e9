"""The agent's check of the world's mission state, ROS-free (the node decodes and verifies it first)."""
import json
import math

from uav_search_agent.model.uav_model import model_mismatch

MODES = ("lockstep", "realtime")


def mission_differences(mode, period, uav_model, own_model):
    """The lines naming where the world's UAV model differs from ``own_model``
    (parameters.uav_model); [] if it agrees or ``uav_model`` is None (already
    checked). Raises ValueError with the reason a mission state is refused: an
    unknown mode, a period that is not a positive number, or a ``uav_model`` that
    is not a JSON object {name: value}."""
    if mode not in MODES or not (math.isfinite(period) and period > 0):
        raise ValueError(f"mission state with mode {mode!r} and period {period:g}")
    if uav_model is None:
        return []
    try:
        theirs = json.loads(uav_model)
        if not isinstance(theirs, dict):
            raise ValueError("not an object")
        return model_mismatch(own_model, theirs)
    except (ValueError, TypeError, OverflowError):   # not JSON, not {name: value}, or numbers beyond float
        raise ValueError("uav_model is not a JSON object of the UAV model's values") from None
