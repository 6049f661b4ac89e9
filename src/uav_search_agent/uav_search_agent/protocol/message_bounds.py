"""Bounds on every field of an inbound message, and pure checks against them.

A message within these bounds cannot make a receiver overflow, allocate
without bound or stall: sizes and counts are capped, every number is finite
and inside the flight envelope of dynamics.py (eq. 28). Each check raises an
OutOfBounds (a ValueError) whose str() is a one-line reason with plain
numbers, and nothing else, whatever it is given (NaN, inf, 1e300, 10**400,
strings, None).

Where a plan's start state may be (``planar_margin``): a UAV whose start
state is farther than m = reach(seeker, z_max) + h T V from the region, with
reach the largest horizontal footprint distance (seeker.reach: 113.7 m at
100 m altitude, 125.1 m at 110 m), h the longest plan (max_inputs), T the
period and V the speed, cannot see any point of the region during the plan
(it moves at most h T V), so rejecting its plan loses no coverage
information. Honest UAVs do leave the region (the SM-MPC flies straight once
nothing is left to explore), so such a rejection is routine, not an attack.
Observations come from the world and carry the receiver's own state: check
them with region=None (finite, |x|, |y| <= max_abs_position, envelope).
"""
from dataclasses import dataclass
import math
import numbers

import numpy as np

from uav_search_agent.parameters import in_range

STATE_FIELDS = ("x", "y", "z", "flight_path_angle", "heading", "yaw_rate", "yaw_rate_derivative")


class OutOfBounds(ValueError):
    """An inbound field outside its documented bound; str() is the reason to log."""


@dataclass(frozen=True)
class MessageBounds:
    max_message_bytes: int = 1 << 20      # serialized message, bytes (our largest estimates: ~92 KB)
    max_targets: int = 64                 # targets listed in one estimate or observation (>= scenario.target_count)
    max_target_id: int = 1000             # target ids are 1..max_target_id (scenario ids are 1..target_count <= 1000)
    max_set_vertices: int = 20000         # vertices of one PolygonSet, all members and rings
    max_inputs: int = 64                  # inputs in one plan: the cover planner shares 64, the SM-MPC h <= 6
    max_tasks: int = 1024                 # task ids in a plan's claims are 0..max_tasks-1 (a 1 km region: 52 lanes)
    max_uavs: int = 1024                  # UAVs a plan's news lists (seen_uavs: ids 0..max_uavs-1)
    max_step: int = 10**7                 # step numbers are 0..max_step (10^7 steps of 0.5 s: 58 days)
    altitude: float = 100.0               # the scenario's flight altitude, m
    altitude_tolerance: float = 10.0      # |z - altitude| allowed, m
    max_flight_path_angle: float = 0.1    # |gamma|, rad (the scenario flies level: gamma = 0)
    max_abs_heading: float = 2 * math.pi  # |psi|, rad (dynamics.step wraps psi to [-pi, pi])
    max_abs_position: float = 1.0e6       # |x|, |y| of any state, m (a 600 s mission flies < 10 km)
    tolerance: float = 1e-9               # absolute slack on the input and yaw-rate bounds (rad/s^2, rad/s)
    max_per_step: int = 8                 # signature checks per step, sender and topic (protocol/admission.py)
    late_steps: int = 20                  # oldest estimate admitted, steps behind the receiver's (>= link.max_delay)

    def validate(self):
        in_range(self, "bounds.")
        if not self.altitude_tolerance < self.altitude:
            raise ValueError("bounds.altitude_tolerance must be below bounds.altitude (UAVs fly above ground)")
        return self


def _fmt(v):
    """A plain, short rendering of any value (no numpy reprs, no 4000-digit ints)."""
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, numbers.Integral):
        v = int(v)
        return str(v) if abs(v) < 10**18 else f"an integer of {v.bit_length()} bits"
    if isinstance(v, numbers.Real):
        try:
            return f"{float(v):.6g}"
        except (OverflowError, ValueError):
            return "an unrepresentable number"
    return f"a {type(v).__name__}"


def _real(name, v):
    """``v`` as a finite float, or OutOfBounds."""
    if isinstance(v, bool) or not isinstance(v, numbers.Real):
        raise OutOfBounds(f"{name} must be a number, got {_fmt(v)}")
    try:
        f = float(v)
    except (OverflowError, ValueError, TypeError):
        raise OutOfBounds(f"{name} = {_fmt(v)} is not representable as a float") from None
    if not math.isfinite(f):
        raise OutOfBounds(f"{name} must be finite, got {_fmt(f)}")
    return f


def _within(name, v, limit, unit=""):
    f = _real(name, v)
    if not abs(f) <= limit:
        raise OutOfBounds(f"|{name}| = {_fmt(abs(f))}{unit} exceeds {_fmt(limit)}{unit}")
    return f


def _count(name, v, top, lo=0):
    if isinstance(v, bool) or not isinstance(v, numbers.Integral):
        raise OutOfBounds(f"{name} must be an integer, got {_fmt(v)}")
    if not lo <= int(v) <= top:
        raise OutOfBounds(f"{name} = {_fmt(v)} is outside [{lo}, {top}]")
    return int(v)


def planar_margin(bounds, seeker, dynamics):
    """m of the module docstring: how far outside the region a plan may start, m."""
    from uav_search_agent.model.seeker import reach
    return reach(seeker, bounds.altitude + bounds.altitude_tolerance) + \
        bounds.max_inputs * dynamics.period * dynamics.speed


def _get(state, name):
    try:
        return state[name] if isinstance(state, dict) else getattr(state, name)
    except (KeyError, AttributeError):
        raise OutOfBounds(f"state has no {name}") from None


def check_state(state, bounds, dynamics, seeker=None, region=None):
    """The 7 fields of x^u (a UavState or a mapping) as floats, in STATE_FIELDS order.

    Always: finite, |x|, |y| <= max_abs_position, the flight envelope
    (altitude, |gamma|, |psi|, |r| <= yaw_rate_bound, |a| <= input_bound).
    With a ``region`` (x0, y0, x1, y1) and ``seeker``: (x, y) within
    planar_margin of it, for plan start states.
    """
    vals = [_real(f"state.{n}", _get(state, n)) for n in STATE_FIELDS]
    x, y, z, gamma, psi, r, a = vals
    _within("state.x", x, bounds.max_abs_position, " m")
    _within("state.y", y, bounds.max_abs_position, " m")
    if not abs(z - bounds.altitude) <= bounds.altitude_tolerance:
        raise OutOfBounds(f"state.z = {_fmt(z)} m is outside {_fmt(bounds.altitude)} +- "
                          f"{_fmt(bounds.altitude_tolerance)} m")
    _within("state.flight_path_angle", gamma, bounds.max_flight_path_angle, " rad")
    _within("state.heading", psi, bounds.max_abs_heading, " rad")
    _within("state.yaw_rate", r, dynamics.yaw_rate_bound + bounds.tolerance, " rad/s")
    _within("state.yaw_rate_derivative", a, dynamics.input_bound + bounds.tolerance, " rad/s^2")
    if region is not None:
        if seeker is None:
            raise TypeError("check_state with a region needs the seeker parameters")
        m = planar_margin(bounds, seeker, dynamics)
        x0, y0, x1, y1 = region
        if not (x0 - m <= x <= x1 + m and y0 - m <= y <= y1 + m):
            raise OutOfBounds(f"state ({_fmt(x)}, {_fmt(y)}) m is more than {_fmt(m)} m outside the region")
    return vals


def check_input(u, bounds, dynamics, name="input"):
    """One control input u as a float with |u| <= input_bound (+ tolerance)."""
    return _within(name, u, dynamics.input_bound + bounds.tolerance, " rad/s^2")


def _capped_len(name, items, top, counted):
    """len(items), at most ``top``: checked before any item is read."""
    try:
        n = len(items)
    except TypeError:
        raise OutOfBounds(f"{name} must be a sequence, got {_fmt(items)}") from None
    if n > top:
        raise OutOfBounds(f"{n} {counted} exceed {top}")
    return n


def check_inputs(inputs, bounds, dynamics):
    """A plan's input sequence u_{k..k+h-1} as a tuple of floats: at most max_inputs, each bounded."""
    _capped_len("inputs", inputs, bounds.max_inputs, "inputs")
    return tuple(check_input(u, bounds, dynamics, f"input {k}") for k, u in enumerate(inputs))


def check_claims(claims, bounds):
    """A plan's claimed task ids as a tuple of ints: at most max_tasks, each in [0, max_tasks), no repeats."""
    _capped_len("claims", claims, bounds.max_tasks, "claims")
    out = tuple(_count("task id", t, bounds.max_tasks - 1) for t in claims)
    if len(set(out)) != len(out):
        raise OutOfBounds(f"task {next(t for t in out if out.count(t) > 1)} claimed twice")
    return out


def check_seen(uavs, steps, bounds, step):
    """A plan's news ((uav, step), ...): at most max_uavs pairs, ids in [0, max_uavs),
    no repeats, each step no later than the plan's own ``step``."""
    _capped_len("seen uavs", uavs, bounds.max_uavs, "seen uavs")
    if _capped_len("seen steps", steps, bounds.max_uavs, "seen steps") != len(uavs):
        raise OutOfBounds(f"{len(uavs)} seen uavs but {len(steps)} seen steps")
    ids = check_uav_ids(uavs, bounds, "seen uav", "seen twice")
    return tuple(zip(ids, (_count("seen step", s, step) for s in steps)))


def check_uav_ids(ids, bounds, name="uav", twice="listed twice"):
    """UAV ids as a tuple of ints: at most max_uavs, each in [0, max_uavs), no repeats."""
    _capped_len(f"{name}s", ids, bounds.max_uavs, f"{name}s")
    out = tuple(_count(name, u, bounds.max_uavs - 1) for u in ids)
    if len(set(out)) != len(out):
        raise OutOfBounds(f"UAV {next(u for u in out if out.count(u) > 1)} {twice}")
    return out


def check_target_ids(ids, bounds):
    """Target ids as a list of ints: at most max_targets, each in [1, max_target_id], no repeats."""
    _capped_len("target ids", ids, bounds.max_targets, "targets")
    out = [_count("target id", j, bounds.max_target_id, lo=1) for j in ids]
    if len(set(out)) != len(out):
        raise OutOfBounds(f"target {next(j for j in out if out.count(j) > 1)} listed twice")
    return out


def check_step(step, bounds, now=None):
    """A step number in [0, max_step], and not after ``now`` if given (future steps are rejected)."""
    k = _count("step", step, bounds.max_step)
    if now is not None and k > now:
        raise OutOfBounds(f"step {k} is in the future (now {_fmt(now)})")
    return k


def check_message_bytes(size, bounds, what="message"):
    """A size in bytes (a serialized message, or a payload in one), at most max_message_bytes."""
    if not _count(f"{what} size", size, 2**63) <= bounds.max_message_bytes:
        raise OutOfBounds(f"{what} of {size} bytes exceeds bounds.max_message_bytes {bounds.max_message_bytes}")
    return int(size)


def check_vertex_count(count, bounds):
    """The vertex count of one PolygonSet (all members and rings, closing points
    excluded), at most max_set_vertices."""
    if not _count("vertex count", count, 2**63) <= bounds.max_set_vertices:
        raise OutOfBounds(f"{count} vertices exceed bounds.max_set_vertices {bounds.max_set_vertices}")
    return int(count)


def check_base_step(base, step):
    """A delta estimate's base step: an integer before its own ``step``."""
    b = _count("base step", base, 2**63)
    if not b < step:
        raise OutOfBounds(f"base step {b} is not before the estimate's step {_fmt(step)}")
    return b


def check_piece_index(index, size):
    """A delta's piece list (flat indices l * T + t) as an int array: at most ``size``
    entries, each in [0, size), strictly increasing (no repeats)."""
    _capped_len("piece indices", index, size, "pieces")
    out = np.array([_count("piece index", i, size - 1) for i in index], dtype=np.int64)
    if len(out) > 1 and not np.all(np.diff(out) > 0):
        raise OutOfBounds("piece indices are not strictly increasing (repeated or out of order)")
    return out


def check_digest(digest, length):
    """A state digest: exactly ``length`` bytes."""
    if len(digest) != length:
        raise OutOfBounds(f"state digest of {len(digest)} bytes, expected {length}")
    return bytes(digest)
