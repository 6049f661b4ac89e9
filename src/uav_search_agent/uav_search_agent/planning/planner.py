"""The planner interface: what the agent calls to plan (agent.py).

A planner turns the UAV's state, its unexplored sets Xbar_{i,l} and the plans
of its lower-id neighbours into its inputs u_{i,k:k+h-1} (paper Sec. V: the
first is applied, the rest tell the neighbours where it goes). A planner that
shares the survey as tasks (cover) also hears the claims in every neighbour's
plan and names its own, which travel with its plan (PlannedInputs.claims).
"""
from abc import ABC, abstractmethod

from uav_search_agent.protocol.claims import Claims


class Planner(ABC):
    @abstractmethod
    def plan(self, state, unexplored, neighbour_plans=()):
        """The inputs from ``state`` (the first is applied). neighbour_plans:
        [(start_state, inputs)] of the lower-id neighbours in range."""

    def prepare(self, state):
        """Work of the next ``plan`` from ``state`` that needs neither the
        unexplored sets nor the neighbours' plans, done while the agent waits
        for them. None by default."""

    def hear(self, sender, step, claims):
        """The tasks.Claims in ``sender``'s plan of ``step`` (any neighbour, any
        step, as they arrive). Ignored by default."""

    def in_range(self, step, neighbours):
        """Step ``step`` begins with the UAVs ``neighbours`` in range (its
        observation's list), before any plan of it is heard. Ignored by default."""

    def claims(self):
        """The tasks.Claims sent with this UAV's plan. None by default."""
        return Claims()
