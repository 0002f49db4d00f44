"""A standard safety-scenario suite in both simulators: ``python -m larl.safety_suite --sim highway --decider keep``.

Scripted test cases in the shapes of the industry's families (ASAM OpenSCENARIO's ALKS
scenarios and UN R157's cut-in, lead-vehicle braking, stationary target and cut-out tests),
with the parameter ranges extended to highway speeds (ego 20-30 m/s, the planner's speed limit;
actors up to 35 m/s), plus long vehicles (12-18 m). Each family is a grid over its parameters
(:data:`FAMILIES`); every case is a :class:`larl.scene.Scene` on a three-lane road with the ego
in the middle lane, run for ``CASE_DURATION``.

The **oracle** (:func:`avoidable`) says whether a case is avoidable by braking in lane under the
ego's limits: the ego holds its initial speed until it can first react, then brakes at ``a_min``
to a stop, straight in its lane, against the scripted actors (who react to nothing). It reacts at
t = 0 to a threat present from the start (a slower vehicle ahead occupying its lane, by body), and
otherwise one control step after the first control step at which a threat appears: the nearest
vehicle ahead in its lane slows down, or a vehicle enters its lane ahead (cut-in), or a leader
leaves and reveals a slower one (cut-out). A 5-Hz planner observes an event at the next sample
and sees a speed change after two, so it cannot do better than that.

Results (one row per case: family, parameters, the oracle's verdict, collision, unsolvable
steps, minimum bumper gap) go to ``eval/results/safety/<sim>__<decider>.csv``, case by case into
``<sim>__<decider>.partial.jsonl`` while it runs (a stopped run resumes from it); ``make report``
tabulates them (:func:`larl.report.safety_table`).
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm import tqdm

from larl.config import SIMULATORS, PlannerConfig
from larl.geometry import bodies_overlap
from larl.paths import RESULTS
from larl.scene import Actor, LaneChange, Scene, SpeedChange
from larl.state import TrafficState, VehicleState
from larl.step_log import bumper_gap

SAFETY_DIR = RESULTS / "safety"
CASE_DURATION = 10.0  # [s]
SUITE_ROAD = "lane-3-density-1.0"  # the road the cases are placed on (their traffic is scripted: no density)
LANES, EGO_LANE = 3, 1
EVENT_TIME = 1.0  # [s] when the scripted manoeuvre starts
ORACLE_STEP = 0.01  # [s] time grid of the oracle's open-loop check
EGO_X = 100.0  # [m]

# family → parameter grid (name → values); the product of the values is the family's cases
FAMILIES: dict[str, dict[str, tuple[float, ...]]] = {
    # a car from the left lane cuts in ahead: bumper gap [m] at t = 0, its speed relative to the ego
    # [m/s], its lateral speed [m/s]; the cut starts at EVENT_TIME
    "cut-in": {"ego_speed": (20.0, 30.0), "gap": (5.0, 15.0, 30.0), "relative_speed": (-10.0, -5.0, 0.0, 5.0),
               "lateral_speed": (0.5, 1.0, 2.0)},
    # the leader at the ego's speed and a time headway [s] brakes at EVENT_TIME to a stop [m/s²]
    "lead-braking": {"ego_speed": (20.0, 30.0), "headway": (0.8, 1.5, 2.5), "deceleration": (4.0, 6.0, 8.0, 9.5)},
    # a stopped vehicle in the ego's lane at a distance [m] (bumper gap)
    "stationary": {"ego_speed": (20.0, 25.0, 30.0), "distance": (30.0, 60.0, 100.0, 150.0)},
    # the leader (ego's speed, 1.5-s headway) changes to the left lane at EVENT_TIME, revealing a stopped
    # vehicle a distance [m] ahead of it
    "cut-out": {"ego_speed": (20.0, 30.0), "distance": (20.0, 40.0, 70.0), "lateral_speed": (1.0, 2.0)},
    # a truck of a length [m] ahead: braking at 6 m/s² from a headway [s] (distance 0), or stopped at a
    # distance [m] (headway 0)
    "long-vehicle": {"ego_speed": (20.0, 30.0), "length": (12.0, 18.0), "headway": (0.0, 1.0, 2.0),
                     "distance": (0.0, 40.0, 80.0)},
}


@dataclass(frozen=True)
class Case:
    family: str
    params: tuple[tuple[str, float], ...]
    scene: Scene

    @property
    def name(self) -> str:
        return self.scene.name


def _lane_x(gap: float, ego_length: float, length: float) -> float:
    """Centre x [m] of a vehicle ``gap`` [m] (bumper to bumper) ahead of the ego at EGO_X."""
    return EGO_X + gap + (ego_length + length) / 2.0


def build_case(family: str, **p: float) -> Case:
    """The case of ``family`` with parameters ``p`` (an unknown family or parameter is a ``ValueError``)."""
    if family not in FAMILIES:
        raise ValueError(f"unknown case family {family!r}; known: {', '.join(FAMILIES)}")
    if set(p) != set(FAMILIES[family]):
        raise ValueError(f"case family {family!r} takes {', '.join(FAMILIES[family])}; got {', '.join(p)}")
    v = p["ego_speed"]
    ego = Actor(EGO_LANE, EGO_X, v)
    if family == "cut-in":
        speed = v + p["relative_speed"]
        actors = (Actor(EGO_LANE - 1, _lane_x(p["gap"], ego.length, 5.0), speed,
                        events=(LaneChange(EVENT_TIME, EGO_LANE, p["lateral_speed"]),)),)
    elif family == "lead-braking":
        actors = (Actor(EGO_LANE, _lane_x(p["headway"] * v, ego.length, 5.0), v,
                        events=(SpeedChange(EVENT_TIME, p["deceleration"], 0.0),)),)
    elif family == "stationary":
        actors = (Actor(EGO_LANE, _lane_x(p["distance"], ego.length, 5.0), 0.0),)
    elif family == "cut-out":
        leader_x = _lane_x(1.5 * v, ego.length, 5.0)
        actors = (Actor(EGO_LANE, leader_x, v, events=(LaneChange(EVENT_TIME, EGO_LANE - 1, p["lateral_speed"]),)),
                  Actor(EGO_LANE, leader_x + 5.0 + p["distance"], 0.0))
    else:  # long-vehicle
        if (p["headway"] > 0) == (p["distance"] > 0):
            raise ValueError(f"long-vehicle: give a headway (braking truck) or a distance (stopped truck): {p}")
        if p["headway"] > 0:
            truck = Actor(EGO_LANE, _lane_x(p["headway"] * v, ego.length, p["length"]), v, length=p["length"],
                          width=2.5, kind="truck", events=(SpeedChange(EVENT_TIME, 6.0, 0.0),))
        else:
            truck = Actor(EGO_LANE, _lane_x(p["distance"], ego.length, p["length"]), 0.0, length=p["length"],
                          width=2.5, kind="truck")
        actors = (truck,)
    label = ",".join(f"{k}={value:g}" for k, value in p.items())
    return Case(family, tuple(p.items()), Scene(f"{family}[{label}]", LANES, CASE_DURATION, ego, actors))


def cases(families: list[str] | None = None) -> list[Case]:
    """Every case of the named families (default: all), in grid order."""
    out = []
    for family in families or list(FAMILIES):
        if family not in FAMILIES:
            raise ValueError(f"unknown case family {family!r}; known: {', '.join(FAMILIES)}")
        grid = FAMILIES[family]
        for values in itertools.product(*grid.values()):
            p = dict(zip(grid, values, strict=True))
            if family == "long-vehicle" and (p["headway"] > 0) == (p["distance"] > 0):
                continue  # a truck either brakes from a headway or stands at a distance
            out.append(build_case(family, **p))
    return out


# ------------------------------------------------------------------------------------------- oracle
def _ego_at(scene: Scene, brake_time: float, a_min: float, t: float) -> VehicleState:
    """The oracle's ego at ``t``: constant speed until ``brake_time``, then a_min to a stop."""
    ego = scene.ego
    v0, decel = ego.speed, -a_min
    if t <= brake_time:
        x, v = ego.x + v0 * t, v0
    else:
        tau = min(t - brake_time, v0 / decel)
        x, v = ego.x + v0 * brake_time + v0 * tau - 0.5 * decel * tau**2, v0 - decel * tau
    return VehicleState(x, ego.lane * scene.lane_width, v, 0.0, 0.0, ego.lane, ego.length, ego.width, 0)


def threat_time(scene: Scene, step: float) -> float | None:
    """The first time [s] on the control grid ``step`` at which the nearest vehicle ahead occupying
    the ego's lane (the ego holding its speed) is slower than the ego or slowing down; None if never."""
    ego = scene.ego
    for k in range(int(round(scene.duration / step)) + 1):
        t = k * step
        here = _ego_at(scene, math.inf, -1.0, t)
        others = tuple(scene.vehicle_state(i, t) for i in range(len(scene.actors)))
        state = TrafficState(here, others, scene.lanes, scene.lane_width, t, EGO_LANE)
        leader = state.leader(EGO_LANE, occupancy=True)
        if leader is None:
            continue
        before = scene.vehicle_state(leader.id - 1, max(t - step, 0.0))
        if leader.vx < ego.speed or (k > 0 and leader.vx < before.vx - 1e-9):
            return t
    return None


def avoidable(case: Case, planner: PlannerConfig) -> bool:
    """Whether braking in lane at ``a_min`` from the earliest reaction (module docstring) avoids
    every actor for the whole case."""
    scene, step = case.scene, planner.dt
    onset = threat_time(scene, step)
    if onset is None:
        return True
    brake = 0.0 if onset == 0.0 else onset + step
    for t in np.arange(0.0, scene.duration + ORACLE_STEP / 2, ORACLE_STEP):
        ego = _ego_at(scene, brake, planner.a_min, float(t))
        if any(bodies_overlap(ego, scene.vehicle_state(i, float(t))) for i in range(len(scene.actors))):
            return False
    return True


# ------------------------------------------------------------------------------------------- driving
def run_case(env, decider, case: Case) -> dict:
    """Drive ``case`` with ``decider`` in ``env`` (a :class:`larl.env.LARLEnv` of CASE_DURATION)."""
    from larl.metrics import step_record
    from larl.taxonomy import classify

    obs, _ = env.reset_scene(case.scene)
    steps, min_gap = [], math.inf
    while True:
        action = int(decider.decide(obs[None], [case.scene.name])[0])
        obs, _, terminated, truncated, info = env.step(action)
        steps.append(step_record(info, 0.0, env.last_timing["solve"]))
        state = env.state
        ahead = [bumper_gap(state.ego, v) for v in state.vehicles_ahead(EGO_LANE, occupancy=True)]
        min_gap = min([min_gap, *ahead])
        if terminated or truncated:
            break
    collided = any(s["collision"] for s in steps)
    return {"collision": collided, "unsolvable_steps": sum(s["unsolvable"] for s in steps),
            "min_gap": round(min_gap, 2) if math.isfinite(min_gap) else None,
            "failure_class": classify(steps, True, env.config.scenario.dt)}


class OtherRunError(ValueError):
    """A partial results file that belongs to another simulator or decider."""


def run_suite(sim: str, decider_name: str, families: list[str] | None = None, checkpoint: Path | None = None,
              compile: bool = False, partial: Path | None = None) -> pd.DataFrame:
    """Every case of ``families`` in ``sim`` with the decider; one row per case. With ``partial``,
    each row is appended to that JSON-lines file as soon as its case ends, and the cases already in it are
    not driven again (a stopped run resumes)."""
    from larl.deciders import decider_info, make_decider
    from larl.env import LARLEnv

    selected = cases(families)
    done = pd.read_json(partial, lines=True) if partial is not None and partial.exists() else pd.DataFrame()
    if len(done) and (set(done["sim"]) != {sim} or set(done["decider"]) != {decider_name}):
        raise OtherRunError(f"{partial} holds another run ({', '.join(sorted(set(done['sim'])))} / "
                         f"{', '.join(sorted(set(done['decider'])))}); remove it to start afresh")
    finished = set(done["case"]) if len(done) else set()
    todo = [case for case in selected if case.name not in finished]
    if finished:
        print(f"resuming from {partial}: {len(selected) - len(todo)} of {len(selected)} cases already driven")
    env = LARLEnv(SUITE_ROAD, simulator=sim, planner=decider_info(decider_name).planner, vehicles_count=0,
                  duration=CASE_DURATION)
    decider = make_decider(decider_name, env.observation_space, env.action_space, checkpoint, compile=compile)
    rows = []
    try:
        for case in tqdm(todo, desc=f"{decider_name} on {sim}", unit="case"):
            row = {"sim": sim, "decider": decider_name, "family": case.family, "case": case.name,
                   **dict(case.params), "oracle_avoidable": avoidable(case, env.config.planner),
                   **run_case(env, decider, case)}
            rows.append(row)
            if partial is not None:
                with partial.open("a") as f:  # one JSON line per case: the families' columns differ
                    f.write(json.dumps(row, default=lambda value: value.item()) + "\n")
    finally:
        env.close()
    driven = pd.DataFrame(rows)
    if not finished:
        return driven
    order = {case.name: i for i, case in enumerate(selected)}
    both = pd.concat([done[done["case"].isin(order)], driven], ignore_index=True)
    return both.sort_values("case", key=lambda names: names.map(order)).reset_index(drop=True)


def main(argv: list[str] | None = None) -> pd.DataFrame:
    from larl.deciders import DECIDERS, decider_info
    from larl.evaluate import checked_checkpoint

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sim", default="highway", choices=SIMULATORS)
    parser.add_argument("--decider", default="keep", choices=DECIDERS)
    parser.add_argument("--family", action="append", help=f"only these families (repeatable): {', '.join(FAMILIES)}")
    parser.add_argument("--checkpoint", type=Path, default=None,
                        help=f"a trained decider's checkpoint (default: the shipped one of {SUITE_ROAD}'s protocol)")
    parser.add_argument("--compile", action="store_true", help="LA-RL: compile the frozen layers")
    parser.add_argument("--out", type=Path, default=None, help=f"CSV (default {SAFETY_DIR}/<sim>__<decider>.csv)")
    args = parser.parse_args(argv)
    for family in args.family or []:
        if family not in FAMILIES:
            parser.error(f"unknown case family {family!r}; known: {', '.join(FAMILIES)}")
    if decider_info(args.decider).checkpoint:
        args.checkpoint, _ = checked_checkpoint(parser, args.decider, args.checkpoint, [SUITE_ROAD])
    out = args.out or SAFETY_DIR / f"{args.sim}__{args.decider}.csv"
    out.parent.mkdir(parents=True, exist_ok=True)
    partial = out.with_suffix(".partial.jsonl")
    try:
        rows = run_suite(args.sim, args.decider, args.family,
                         args.checkpoint if decider_info(args.decider).checkpoint else None, args.compile, partial)
    except OtherRunError as error:  # raised before anything is driven
        parser.error(str(error))
    rows.to_csv(out, index=False)
    partial.unlink(missing_ok=True)
    avoid = rows[rows["oracle_avoidable"]]
    print(f"{len(rows)} cases ({len(avoid)} avoidable in lane): collisions in avoidable cases "
          f"{int(avoid['collision'].sum())}, in unavoidable {int(rows[~rows['oracle_avoidable']]['collision'].sum())}"
          f" → {out}")
    return rows


if __name__ == "__main__":
    main()
