"""The planner interface: what the agent calls to plan (agent.py).

A planner turns the UAV's state, its unexplored sets Xbar_{i,l} and the plans
of its lower-id neighbours into its inputs u_{i,k:k+h-1} (paper Sec. V: the
first is applied, the rest tell the neighbours where it goes).
"""
from abc import ABC, abstractmethod


class Planner(ABC):
    @abstractmethod
    def plan(self, state, unexplored, neighbour_plans=()):
        """The inputs from ``state`` (the first is applied). neighbour_plans:
        [(start_state, inputs)] of the lower-id neighbours in range."""

    def prepare(self, state):
        """Work of the next ``plan`` from ``state`` that needs neither the
        unexplored sets nor the neighbours' plans, done while the agent waits
        for them. None by default."""
