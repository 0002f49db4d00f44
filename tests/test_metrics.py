"""Per-track metrics on hand-made step logs with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from larl.config import REVERSAL_WINDOW, STANDSTILL_SPEED, TTC_CAP
from larl.metrics import STEP_FIELDS, step_record, track_metrics
from tests.conftest import DT, step


def metrics(steps, duration_steps=None, start_lane=1):
    return track_metrics(steps, DT, duration_steps or len(steps), 100.0, start_lane)


def test_constant_speed_track_has_zero_jerk_and_succeeds():
    m = metrics([step(k) for k in range(10)])
    assert m["success"] and m["success_steps"] == 10 and not m["collision"]
    assert (m["avg_jerk"], m["avg_acceleration"], m["avg_velocity"]) == (0.0, 0.0, 25.0)
    assert m["progress"] == pytest.approx(50.0) and m["driving_time"] == pytest.approx(2.0)
    assert m["lane_changes"] == 0 and m["control_efficiency"] == pytest.approx(0.01)


def test_collision_at_step_k_ends_success():
    steps = [step(k) for k in range(4)] + [step(4, collision=True)]
    m = metrics(steps, duration_steps=10)
    assert not m["success"] and m["collision"] and m["success_steps"] == 4 and m["steps"] == 5
    assert m["driving_time"] == pytest.approx(1.0)


def test_an_unsolvable_step_is_a_failure_and_so_is_a_short_track():
    m = metrics([step(0), step(1, unsolvable=True), step(2)])
    assert not m["success"] and m["success_steps"] == 1 and m["unsolvable_steps"] == 1
    assert not metrics([step(0), step(1)], duration_steps=5)["success"]


def test_two_left_changes_and_one_right():
    lanes = [1, 1, 0, 0, 1, 1, 0]  # starting in lane 2: left, left, right, left
    m = metrics([step(k, lane=lane) for k, lane in enumerate(lanes)], start_lane=2)
    assert (m["lane_changes_left"], m["lane_changes_right"], m["lane_changes"]) == (3, 1, 4)
    m = metrics([step(0, lane=0), step(1, lane=0)], start_lane=2)  # two lanes in one step count once
    assert m["lane_changes_left"] == 1


def test_ttc_score_with_and_without_a_closing_leader():
    assert metrics([step(k) for k in range(4)])["ttc_score"] == TTC_CAP  # no closing leader
    closing = [step(0, ttc=4.0), step(1, ttc=2.0), step(2), step(3, ttc=100.0)]
    assert metrics(closing)["ttc_score"] == pytest.approx((4.0 + 2.0 + TTC_CAP + TTC_CAP) / 4)


def test_jerk_and_acceleration_from_the_commanded_accelerations():
    m = metrics([step(0, acceleration=0.0), step(1, acceleration=1.0), step(2, acceleration=-1.0)])
    assert m["avg_jerk"] == pytest.approx((1.0 + 2.0) / 2 / DT)
    assert m["avg_acceleration"] == pytest.approx(2.0 / 3)


def test_step_record_from_env_info():
    plan = np.array([[95.0, 4.0, 25.0, 0.0], [100.0, 4.0, 25.0, 0.0], [105.04, 3.5, 25.0, -0.1]])  # (N+1, 4)
    info = {key: 0.0 for key in STEP_FIELDS} | {"ttc": float("inf"), "leader_gap": 12.0, "lane": 2, "collision": 0,
                                                "x": 100.0, "y": 4.0, "plan": plan}
    record = step_record(info, decision_time=0.03, solve_time=0.001)
    assert record["ttc"] is None and record["leader_gap"] == 12.0 and record["lane"] == 2
    assert record["collision"] is False and record["decision_time"] == 0.03 and list(record) == list(STEP_FIELDS)
    assert record["plan"] == [[0.0, 0.0], [5.0, -0.5]]  # steps 1..N relative to the ego after the step
    assert step_record(info | {"plan": None}, 0.03, 0.001)["plan"] is None  # meta-actions: no planner


def test_offroad_fails_a_track_unless_allowed_and_reversing_is_flagged():
    steps = [step(k) for k in range(10)]
    steps[4] = step(4, offroad=True)
    m = track_metrics(steps, DT, 10, 100.0, 1)
    assert not m["success"] and (m["failure"], m["failure_step"], m["success_steps"]) == ("offroad", 4, 4)
    assert track_metrics(steps, DT, 10, 100.0, 1, offroad_fails=False)["success"]
    assert not m["reversing"]
    steps[6] = step(6, min_other_speed=-0.2)
    assert track_metrics(steps, DT, 10, 100.0, 1)["reversing"]


def test_reversed_changes_and_the_share_of_lane_keep():
    back_soon = int(REVERSAL_WINDOW / DT)  # steps
    lanes = [1] * 5 + [0] * back_soon + [1] * (back_soon + 1) + [2] * 3  # left; back right in 5 s; right later
    actions = [0] + [1] * (len(lanes) - 1)
    m = metrics([step(k, lane=lane, action=a) for k, (lane, a) in enumerate(zip(lanes, actions, strict=True))])
    assert m["lane_changes"] == 3 and m["reversed_changes"] == 1  # the third is no reversal: 5.2 s later, onward
    assert m["keep_share"] == pytest.approx(1 - 1 / len(lanes))
    slow_return = [1] * 5 + [0] * (back_soon + 1) + [1] * 3
    assert metrics([step(k, lane=lane) for k, lane in enumerate(slow_return)])["reversed_changes"] == 0


def test_standing_time_counts_the_steps_below_walking_pace():
    speeds = [20.0, 8.0, 2.0] + [0.5 * STANDSTILL_SPEED] * 4 + [STANDSTILL_SPEED, 3.0]  # brakes, stands, drives off
    m = metrics([step(k, speed=v) for k, v in enumerate(speeds)])
    assert m["standing_time"] == pytest.approx(4 * DT)
    assert metrics([step(k) for k in range(10)])["standing_time"] == 0.0


def test_backfill_adds_the_later_metrics_to_a_stored_track_and_keeps_the_stored_ones():
    from larl.metrics import backfill

    speeds, lanes = [20.0, 0.5, 0.5, 4.0], [1, 0, 0, 0]
    stored = metrics([step(k, speed=v, lane=lane) for k, (v, lane) in enumerate(zip(speeds, lanes, strict=True))])
    old = {key: value for key, value in stored.items() if key not in ("keep_share", "reversed_changes",
                                                                       "standing_time")}
    backfill(old, {"lane": lanes, "action": [1] * 4, "speed": speeds}, DT)
    assert old["standing_time"] == pytest.approx(2 * DT) and old["keep_share"] == 1.0 and old["reversed_changes"] == 0
    kept = {"keep_share": 0.25, "reversed_changes": 3, "standing_time": 9.0}
    backfill(kept, {"lane": lanes, "action": [1] * 4, "speed": speeds}, DT)
    assert kept == {"keep_share": 0.25, "reversed_changes": 3, "standing_time": 9.0}
