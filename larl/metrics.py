"""The paper's evaluation metrics (Section V-B), computed from per-step logs of one track.

A *step log* is one dict per control step Δt (:func:`step_record` builds it from the env's
``info``): time [s], ego state (x, y [m], speed, vx [m/s], heading [rad]), lane, target lane,
action, control (acceleration [m/s²], steering [rad]), jerk [m/s³], leader gap [m] and TTC [s],
slacks [m], QP solve time and decision time [s], and the flags collision / unsolvable.

Per-track metrics (:func:`track_metrics`), each defined once here and in the README:

- **success**: the track ran its whole duration with no failure: no collision, no unsolvable
  planner step and (``offroad_fails``, on by default) the ego's centre never off the road.
- **failure**: the first failure's kind (``collision``, ``unsolvable``, ``offroad``) or None;
  **failure_step** its step index.
- **success_steps**: control steps before the first failure; all steps of a successful track.
- **reversing**: whether any vehicle (the ego or another) moved backwards at some step
  (negative signed speed); the physics forbids it, the logs prove it.
- **ttc_score** [s]: mean over the track's steps of ``min(TTC_lead, TTC_CAP)``, where
  ``TTC_lead`` = bumper gap / closing speed to the leader in the ego's lane while the ego closes
  in on it, and ``TTC_CAP`` otherwise (no leader, or not closing). Higher is safer; values near
  the cap mean the ego almost never closes in on anyone — passive car-following (or an empty
  road). The paper gives no formula; this one is fixed here.
- **progress** [m]: longitudinal distance driven, x_end − x_start.
- **avg_velocity** [m/s]: mean speed over the steps.
- **avg_jerk** [m/s³]: mean |Δa| / Δt over consecutive steps' commanded accelerations.
- **avg_acceleration** [m/s²]: mean |a| of the commanded accelerations.
- **lane_changes_left / _right / lane_changes**: completed changes of the ego's lane (its centre's
  lane index) between consecutive steps; left lowers the index.
- **reversed_changes**: lane changes that go back to the lane the previous one left, within
  ``REVERSAL_WINDOW`` of it (lateral oscillation).
- **keep_share**: the share of decisions that are lane keep (a decider with a decision period,
  :mod:`larl.decision_period`, decides at some steps only: the others are not decisions).
- **standing_time** [s]: simulated time the ego spent slower than ``STANDSTILL_SPEED`` (stuck in a
  jam: in highway-env, behind background vehicles that crashed into each other and stopped for good).
- **driving_time** [s]: simulated time until the track ended (its duration, or the collision).
- **control_efficiency** [s]: mean wall time of the decider alone per decision (ADRD's "seconds
  per command"), over the steps it decided at.
"""

from __future__ import annotations

import math

import numpy as np

from larl.config import REVERSAL_WINDOW, STANDSTILL_SPEED, TTC_CAP

METRICS_VERSION = 2  # bump when the metrics change meaning: the report refuses to mix versions
# (2: off-road fails a track; failure kinds; neighbours and collision geometry in the step logs)
STEP_FIELDS = ("time", "x", "y", "speed", "vx", "heading", "lane", "target_lane", "action", "acceleration",
               "steering", "jerk", "leader_gap", "ttc", "slack_lon", "slack_lat", "solve_time", "decision_time",
               "decided", "collision", "unsolvable", "offroad", "changing", "aborted_change", "planner_aborted",
               "min_other_speed", "neighbours", "collision_with", "plan")
FLAG_FIELDS = ("collision", "unsolvable", "offroad", "changing", "aborted_change", "planner_aborted")


def step_record(info: dict, decision_time: float, solve_time: float, decided: bool = True) -> dict:
    """One step log from the env's ``info`` plus the decider's and the QP's wall times [s] and whether the
    decider decided at this step."""
    record = {key: info[key] for key in STEP_FIELDS if key in info}
    record.update(decision_time=float(decision_time), solve_time=float(solve_time), decided=bool(decided))
    for key in ("leader_gap", "ttc"):  # JSON has no infinity: no leader / not closing is None
        record[key] = None if not math.isfinite(record[key]) else float(record[key])
    for key in FLAG_FIELDS:
        record[key] = bool(record[key])
    record["min_other_speed"] = None if record["min_other_speed"] is None else round(record["min_other_speed"], 3)
    for key in ("lane", "target_lane", "action"):
        record[key] = int(record[key])
    record["plan"] = plan_offsets(info.get("plan"), info["x"], info["y"])
    return {key: record[key] for key in STEP_FIELDS}


def plan_offsets(plan, x: float, y: float) -> list[list[float]] | None:
    """The planner's predicted ego centres (steps 1..N of its (N+1, 4) trajectory) relative to the ego
    after the step, [dx, dy] in metres to 0.1 / 0.01 m (compact; the results site draws them); None
    without a planner (meta-actions)."""
    if plan is None:
        return None
    return [[round(float(px) - x, 1), round(float(py) - y, 2)] for px, py in np.asarray(plan)[1:, :2]]


def ttc_score(steps: list[dict]) -> float:
    """Mean of ``min(TTC_lead, TTC_CAP)`` over the steps (no closing leader = ``TTC_CAP``)."""
    values = [TTC_CAP if s["ttc"] is None else min(float(s["ttc"]), TTC_CAP) for s in steps]
    return float(np.mean(values)) if values else math.nan


def first_failure(steps: list[dict], offroad_fails: bool = True) -> tuple[str | None, int | None]:
    """(kind, step index) of the first failure: a collision, an unsolvable step or, with
    ``offroad_fails``, the ego's centre off the road; (None, None) when there is none."""
    kinds = ("collision", "unsolvable") + (("offroad",) if offroad_fails else ())
    for i, s in enumerate(steps):
        for kind in kinds:
            if s.get(kind):
                return kind, i
    return None, None


def lane_change_behaviour(lanes: list[int], actions: list[int], dt: float, start_lane: int) -> dict:
    """``reversed_changes`` and ``keep_share`` (see the module docstring) from the ego's lane and the
    action at each step."""
    from larl.config import ACTION_KEEP

    previous_lanes = [start_lane, *lanes[:-1]]
    moves = [(i, lane - before) for i, (before, lane) in enumerate(zip(previous_lanes, lanes, strict=True))
             if lane != before]
    reversed_changes = sum(1 for (i, d), (j, e) in zip(moves[:-1], moves[1:], strict=True)
                           if d == -e and (j - i) * dt <= REVERSAL_WINDOW)
    return {"reversed_changes": reversed_changes,
            "keep_share": sum(a == ACTION_KEEP for a in actions) / len(actions) if actions else math.nan}


def standing_time(speeds, dt: float) -> float:
    """Time [s] at ``speeds`` [m/s] (one per control step ``dt`` [s]) below ``STANDSTILL_SPEED``."""
    return float(np.sum(np.asarray(speeds, dtype=float) < STANDSTILL_SPEED) * dt)


def backfill(metrics: dict, steps: dict, dt: float) -> None:
    """Add to a stored track's ``metrics`` those written after it was stored, from its stored step
    columns ``steps`` (control step ``dt`` [s]): the lane-change behaviour and the standing time."""
    if "keep_share" not in metrics:
        lanes = steps["lane"]
        metrics.update(lane_change_behaviour(lanes, steps["action"], dt, lanes[0]))
    if "standing_time" not in metrics:
        metrics["standing_time"] = standing_time(steps["speed"], dt)


def track_metrics(steps: list[dict], dt: float, duration_steps: int, start_x: float, start_lane: int,
                  offroad_fails: bool = True) -> dict:
    """All per-track metrics of a step log (see the module docstring); ``start_x`` [m] and
    ``start_lane`` are the ego's at reset, ``duration_steps`` the scenario's control steps."""
    if not steps:
        raise ValueError("a track needs at least one step")
    failure, failure_step = first_failure(steps, offroad_fails)
    success = failure is None and len(steps) >= duration_steps
    accelerations = np.array([s["acceleration"] for s in steps])
    lanes = np.array([start_lane] + [s["lane"] for s in steps])
    lane_moves = np.diff(lanes)
    decisions = [s for s in steps if s.get("decided", True)] or steps[:1]  # a run before the flag: every step
    return {
        "success": bool(success),
        "failure": failure,
        "failure_step": failure_step,
        "success_steps": len(steps) if failure_step is None else failure_step,
        "steps": len(steps),
        "collision": any(s["collision"] for s in steps),
        "unsolvable_steps": sum(s["unsolvable"] for s in steps),
        "offroad_steps": sum(bool(s.get("offroad")) for s in steps),
        "reversing": any(s["speed"] < 0 or (s.get("min_other_speed") is not None and s["min_other_speed"] < 0)
                         for s in steps),
        "ttc_score": ttc_score(steps),
        "progress": float(steps[-1]["x"] - start_x),
        "avg_velocity": float(np.mean([s["speed"] for s in steps])),
        "avg_jerk": float(np.mean(np.abs(np.diff(accelerations))) / dt) if len(steps) > 1 else 0.0,
        "avg_acceleration": float(np.mean(np.abs(accelerations))),
        "lane_changes_left": int(np.sum(lane_moves < 0)),
        "lane_changes_right": int(np.sum(lane_moves > 0)),
        "lane_changes": int(np.sum(lane_moves != 0)),
        **lane_change_behaviour([s["lane"] for s in steps], [s["action"] for s in decisions], dt, start_lane),
        "standing_time": standing_time([s["speed"] for s in steps], dt),
        "driving_time": float(len(steps) * dt),
        "control_efficiency": float(np.mean([s["decision_time"] for s in decisions])),
    }


def summarise_tracks(rows, by: list[str]):
    """Per group of ``by`` columns of a DataFrame of per-track metrics (one row per track): the
    table quantities — success rate [%] with its 95 % Wilson interval, and over the tracks the spawn
    oracle calls survivable; means of the metrics (speed, jerk and acceleration also over the
    successful tracks alone, ``*_success``), maximum progress and lane changes, collision count."""
    import pandas as pd

    from larl.stats import wilson_interval

    out = []
    for keys, g in rows.groupby(by, sort=False):
        n, wins = len(g), int(g["success"].sum())
        low, high = wilson_interval(wins, n)
        survivable = g[g["spawn_survivable"].fillna(True).astype(bool)] if "spawn_survivable" in g else g
        won = g[g["success"]]
        out.append({**dict(zip(by, keys if isinstance(keys, tuple) else (keys,), strict=True)),
                    "tracks": n, "success_rate": 100 * wins / n, "sr_low": 100 * low, "sr_high": 100 * high,
                    "survivable_tracks": len(survivable),
                    "sr_survivable": 100 * survivable["success"].mean() if len(survivable) else math.nan,
                    "avg_velocity_success": won["avg_velocity"].mean(), "avg_jerk_success": won["avg_jerk"].mean(),
                    "avg_acceleration_success": won["avg_acceleration"].mean(),
                    "ttc_score": g["ttc_score"].mean(), "avg_progress": g["progress"].mean(),
                    "max_progress": g["progress"].max(), "avg_velocity": g["avg_velocity"].mean(),
                    "avg_jerk": g["avg_jerk"].mean(), "avg_acceleration": g["avg_acceleration"].mean(),
                    "avg_lane_changes": g["lane_changes"].mean(), "left_lc": g["lane_changes_left"].mean(),
                    "right_lc": g["lane_changes_right"].mean(), "max_lc": int(g["lane_changes"].max()),
                    "reversed_share": (g["reversed_changes"].sum() / g["lane_changes"].sum()
                                       if g["lane_changes"].sum() else 0.0),
                    "keep_share": g["keep_share"].mean(),
                    "avg_driving_time": g["driving_time"].mean(),
                    "control_efficiency": g["control_efficiency"].mean(), "collisions": int(g["collision"].sum())})
    return pd.DataFrame(out)
