"""UAV dynamics, paper eq. (28), as DESIGN.md reads its cut-off last rows.

State: position (x, y, z), flight path angle gamma, heading psi, yaw rate r,
yaw-rate derivative a. Per period T, with n sub-steps of T_d = T / n:

    x += T_d V cos(gamma) cos(psi);  y += T_d V cos(gamma) sin(psi)
    z += T_d V sin(gamma);           psi += T_d r;   r += T_d a
    a = u  (held over the period: "yaw-rate derivative+ = u")

|u| <= input_bound and |r| <= yaw_rate_bound (r is clipped). The default
yaw-rate bound 0.3 rad/s gives a minimum turn radius V / r = 55 m.
"""
from dataclasses import dataclass
import math

from uav_search_agent.parameters import in_range


@dataclass(frozen=True)
class UavState:
    """x^u_i of eq. (28). Angles in rad, positions in m."""

    x: float
    y: float
    z: float = 100.0
    flight_path_angle: float = 0.0
    heading: float = 0.0
    yaw_rate: float = 0.0
    yaw_rate_derivative: float = 0.0

    @property
    def position(self):
        return (self.x, self.y, self.z)


@dataclass(frozen=True)
class DynamicsParams:
    period: float = 0.5            # T, s (T^c of the paper)
    speed: float = 16.6            # V^u, m/s
    substeps: int = 5              # T_d = T / substeps
    yaw_rate_bound: float = 0.3    # rad/s
    input_bound: float = 0.15      # rad/s^2
    altitude: float = 100.0        # z, m: every UAV flies level at this altitude

    def validate(self):
        return in_range(self, "dynamics.")


def step(state, u, params):
    """x_{k+1} = f(x_k, u_k), eq. (1)/(28). ``u`` is clipped to the input bound."""
    a = max(-params.input_bound, min(params.input_bound, float(u)))
    dt = params.period / params.substeps
    x, y, z = state.x, state.y, state.z
    psi, r, gamma = state.heading, state.yaw_rate, state.flight_path_angle
    vh, vz = params.speed * math.cos(gamma), params.speed * math.sin(gamma)
    r_max = params.yaw_rate_bound
    cos, sin = math.cos, math.sin
    for _ in range(params.substeps):
        x += dt * vh * cos(psi)
        y += dt * vh * sin(psi)
        z += dt * vz
        psi += dt * r
        r = max(-r_max, min(r_max, r + dt * a))
    return UavState(x, y, z, gamma, math.atan2(sin(psi), cos(psi)), r, a)


def rollout(state, inputs, params):
    """States x_{k+1..k+h} for the input sequence u_{k..k+h-1}."""
    out = []
    for u in inputs:
        state = step(state, u, params)
        out.append(state)
    return out
