"""Bounds on inbound fields (uav_search_agent.protocol.message_bounds), property-tested."""
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from uav_search_agent.model.dynamics import DynamicsParams, UavState, step as dynamics_step
from uav_search_agent.protocol.message_bounds import (STATE_FIELDS, MessageBounds, OutOfBounds, check_input, check_inputs,
                                             check_message_bytes, check_state, check_step, check_target_ids,
                                             check_vertex_count, planar_margin)
from uav_search_agent.model.seeker import SeekerParams, reach

B, D, S = MessageBounds(), DynamicsParams(), SeekerParams()
REGION = (0.0, 0.0, 300.0, 300.0)
M = planar_margin(B, S, D)

# anything a decoded field could hold, and worse
junk = st.one_of(st.floats(), st.floats().map(np.float64), st.integers(), st.integers(min_value=10**300),
                 st.integers(max_value=-10**300), st.just(10**5000), st.sampled_from([1e300, -1e300, math.nan, math.inf]),
                 st.text(max_size=5), st.none(), st.booleans(), st.lists(st.floats(), max_size=2))

LIMITS = {"x": (REGION[0] - M, REGION[2] + M), "y": (REGION[1] - M, REGION[3] + M),
          "z": (B.altitude - B.altitude_tolerance, B.altitude + B.altitude_tolerance),
          "flight_path_angle": (-B.max_flight_path_angle, B.max_flight_path_angle),
          "heading": (-B.max_abs_heading, B.max_abs_heading),
          "yaw_rate": (-D.yaw_rate_bound, D.yaw_rate_bound),
          "yaw_rate_derivative": (-D.input_bound, D.input_bound)}


def in_bound_states():
    return st.fixed_dictionaries({n: st.floats(lo, hi) for n, (lo, hi) in LIMITS.items()})


def assert_plain_one_line(exc):
    text = str(exc)
    assert text and "\n" not in text and len(text) < 200
    assert "np." not in text and "float64(" not in text and "int64(" not in text


def test_margin_is_the_seeker_reach_plus_the_longest_plan_flight():
    assert M == pytest.approx(reach(S, 110.0) + B.max_inputs * 0.5 * 16.6)
    assert 650 < M < 660                       # 125.1 m of reach + 64 inputs of 8.3 m


@settings(max_examples=300)
@given(in_bound_states(), st.booleans())
def test_in_bound_states_are_accepted_as_they_are(fields, as_object):
    state = UavState(**fields) if as_object else fields
    assert check_state(state, B, D, S, REGION) == [fields[n] for n in STATE_FIELDS]


@settings(max_examples=300)
@given(in_bound_states(), st.sampled_from(STATE_FIELDS), st.floats(1e-6, 1e300), st.booleans())
def test_any_field_beyond_its_bound_is_rejected(fields, name, excess, above):
    lo, hi = LIMITS[name]
    fields[name] = hi + excess * max(1.0, abs(hi)) if above else lo - excess * max(1.0, abs(lo))
    with pytest.raises(OutOfBounds, match="state") as exc:
        check_state(fields, B, D, S, REGION)
    assert_plain_one_line(exc.value)


@settings(max_examples=500)
@given(in_bound_states(), st.sampled_from(STATE_FIELDS), junk, st.booleans())
def test_junk_in_a_state_is_rejected_or_in_bounds_never_a_crash(fields, name, value, with_region):
    fields[name] = value
    try:
        vals = check_state(fields, B, D, S, REGION if with_region else None)
    except OutOfBounds as exc:
        assert_plain_one_line(exc)
        return
    got = dict(zip(STATE_FIELDS, vals))
    lo, hi = LIMITS[name] if with_region or name not in ("x", "y") else (-B.max_abs_position, B.max_abs_position)
    assert lo - 1e-9 <= got[name] <= hi + 1e-9


def test_observation_states_may_be_far_outside_the_region_but_not_absurd():
    far = {**{n: 0.0 for n in STATE_FIELDS}, "x": 5000.0, "z": 100.0}
    with pytest.raises(OutOfBounds, match=r"outside the region"):
        check_state(far, B, D, S, REGION)
    assert check_state(far, B, D)[0] == 5000.0
    with pytest.raises(OutOfBounds, match=r"\|state.x\| = 1e\+300 m exceeds 1e\+06 m"):
        check_state({**far, "x": 1e300}, B, D)
    with pytest.raises(OutOfBounds, match="state.z = 1e\\+06 m is outside 100 \\+- 10 m"):
        check_state({**far, "z": 1e6}, B, D)
    with pytest.raises(OutOfBounds, match="state has no heading"):
        check_state({n: 0.0 for n in STATE_FIELDS if n != "heading"}, B, D)


def test_reasons_print_plain_numbers():
    state = {**{n: 0.0 for n in STATE_FIELDS}, "z": np.float64(3000.0)}
    with pytest.raises(OutOfBounds, match="state.z = 3000 m") as exc:
        check_state(state, B, D)
    assert_plain_one_line(exc.value)
    with pytest.raises(OutOfBounds, match="integer of 16610 bits") as exc:
        check_state({**state, "z": 100.0, "x": 10**5000}, B, D)
    with pytest.raises(OutOfBounds, match="must be finite, got nan"):
        check_input(np.float64("nan"), B, D)


def test_honest_flight_stays_in_the_envelope():
    s = UavState(150.0, 150.0, 100.0, heading=3.0)
    for k in range(400):
        s = dynamics_step(s, D.input_bound * (1 if (k // 37) % 2 else -1), D)
        check_state(s, B, D)


@settings(max_examples=300)
@given(st.lists(st.floats(-D.input_bound, D.input_bound), max_size=B.max_inputs))
def test_in_bound_inputs_are_accepted(inputs):
    assert check_inputs(inputs, B, D) == tuple(inputs)


@settings(max_examples=300)
@given(st.lists(st.floats(-D.input_bound, D.input_bound), min_size=1, max_size=B.max_inputs),
       st.integers(0, B.max_inputs - 1), st.floats(1e-6, 1e300), st.booleans())
def test_an_input_beyond_the_bound_is_rejected(inputs, k, excess, negative):
    k %= len(inputs)
    inputs[k] = (D.input_bound + excess) * (-1 if negative else 1)
    with pytest.raises(OutOfBounds, match=f"input {k}") as exc:
        check_inputs(inputs, B, D)
    assert_plain_one_line(exc.value)


@settings(max_examples=300)
@given(st.one_of(st.lists(junk, max_size=B.max_inputs + 2), junk))
def test_junk_inputs_are_rejected_or_in_bounds(inputs):
    try:
        got = check_inputs(inputs, B, D)
    except OutOfBounds as exc:
        assert_plain_one_line(exc)
        return
    assert len(got) <= B.max_inputs and all(abs(u) <= D.input_bound + B.tolerance for u in got)


def test_too_many_inputs_are_rejected_before_reading_them():
    with pytest.raises(OutOfBounds, match="65 inputs exceed 64"):
        check_inputs([0.0] * 65, B, D)
    with pytest.raises(OutOfBounds, match="1000000 inputs exceed 64"):
        check_inputs(range(10**6), B, D)


@settings(max_examples=300)
@given(st.lists(st.integers(1, B.max_target_id), max_size=B.max_targets, unique=True))
def test_in_bound_target_ids_are_accepted(ids):
    assert check_target_ids(ids, B) == ids


@settings(max_examples=500)
@given(st.one_of(st.lists(st.one_of(st.integers(), junk), max_size=B.max_targets + 3), junk))
def test_junk_target_ids_are_rejected_or_in_bounds(ids):
    try:
        got = check_target_ids(ids, B)
    except OutOfBounds as exc:
        assert_plain_one_line(exc)
        return
    assert len(got) <= B.max_targets and len(set(got)) == len(got)
    assert all(1 <= j <= B.max_target_id for j in got)


@pytest.mark.parametrize("ids, reason", [([0], r"outside \[1, 1000\]"), ([1001], "outside"), ([3, 3], "3 listed twice"),
                                         (list(range(1, 66)), "65 targets exceed 64"), ([1.0], "integer"),
                                         ([np.uint32(2), 2], "2 listed twice")])
def test_target_id_reasons(ids, reason):
    with pytest.raises(OutOfBounds, match=reason):
        check_target_ids(ids, B)


@settings(max_examples=300)
@given(st.one_of(st.integers(), junk), st.one_of(st.none(), st.integers(0, B.max_step)))
def test_steps_are_rejected_or_in_bounds(k, now):
    try:
        got = check_step(k, B, now)
    except OutOfBounds as exc:
        assert_plain_one_line(exc)
        return
    assert 0 <= got <= B.max_step and (now is None or got <= now)


def test_step_reasons():
    assert check_step(np.uint64(12), B, now=12) == 12
    with pytest.raises(OutOfBounds, match="step 13 is in the future"):
        check_step(13, B, now=12)
    with pytest.raises(OutOfBounds, match="step = -1 is outside"):
        check_step(-1, B)


def test_sizes_and_vertex_counts():
    assert check_message_bytes(92 * 1024, B) == 92 * 1024
    with pytest.raises(OutOfBounds, match="message of 19300000 bytes exceeds bounds.max_message_bytes 1048576"):
        check_message_bytes(19_300_000, B)
    assert check_vertex_count(250, B) == 250
    with pytest.raises(OutOfBounds, match="20001 vertices exceed bounds.max_set_vertices 20000"):
        check_vertex_count(20001, B)
    assert check_vertex_count(20001, MessageBounds(max_set_vertices=30000)) == 20001    # the bound configured
    with pytest.raises(OutOfBounds, match="vertex count must be an integer"):
        check_vertex_count(1.5, B)


@pytest.mark.parametrize("field, value", [("max_targets", 0), ("max_targets", 1.5), ("max_step", True),
                                          ("altitude", math.nan), ("altitude_tolerance", -1.0),
                                          ("altitude_tolerance", 200.0), ("max_flight_path_angle", 2.0),
                                          ("tolerance", math.inf), ("max_message_bytes", "1")])
def test_bad_bounds_are_rejected_with_their_name(field, value):
    with pytest.raises(ValueError, match=f"bounds.{field}"):
        MessageBounds(**{field: value}).validate()


def test_defaults_validate():
    assert MessageBounds().validate() == MessageBounds()


def test_the_world_metrics_honour_a_max_targets_over_256():
    """The metrics process decodes with the world's bounds: an estimate listing 300
    targets is measured under bounds.max_targets = 300, and rejected with the
    reason under 299 (no hard cap of its own)."""
    from rclpy.serialization import serialize_message
    from shapely.geometry import box
    from uav_search_agent.estimation.estimator import Estimate, EstimatorParams, SetMembershipEstimator
    from uav_search_agent.ros.estimate_messages import estimate_msg
    from uav_search_tools.runner import paper_scenario
    from uav_search_world.metrics_worker import MetricsSetup
    from uav_search_world.ros.metrics_child import make_handler
    targets = {j: box(j % 290, 1, j % 290 + 2, 3) for j in range(1, 301)}
    raw = serialize_message(estimate_msg(1, 0, Estimate(targets, SetMembershipEstimator(8).unexplored)))
    state = UavState(150.0, 150.0, 100.0)
    for max_targets in (300, 299):
        setup = MetricsSetup(paper_scenario(1), 0.5, EstimatorParams(), 8, MessageBounds(max_targets=max_targets))
        rec, _, rejected, unmeasured = make_handler(setup)((0, {1: raw}, {1: state}, False))
        if max_targets == 300:
            assert rejected == [] and unmeasured == [] and rec["step"] == 0
        else:
            assert rec is None and rejected == [(1, "rejected: 300 targets exceed 299")]
