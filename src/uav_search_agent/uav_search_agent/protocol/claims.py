"""The task claims a plan carries (PlannedInputs.claims, seen_uavs, seen_steps):
the record the cover planner's allocation (planning/tasks.py) sends and hears,
kept here so that the message code needs no planner."""
from typing import NamedTuple


class Claims(NamedTuple):
    """What travels with a plan."""
    tasks: tuple = ()       # the task ids the sender holds
    seen: tuple = ()        # ((uav, step), ...): the latest plan step of each other UAV the sender knows of
