"""What turns a method's discrete action into the ego's :class:`larl.state.Control`.

- :class:`PlannerActions` (``actions="lateral"``, LA-RL's and the rule deciders'): 0 left change,
  1 lane keep, 2 right change → the reference (:mod:`larl.planner.reference`) → the MPC-DCBF
  planner (Section IV-C), which may abort a change whose target lane is blocked;
- :class:`MetaActions` (``actions="meta"``, the paper's RL baselines): highway-env's five
  meta-actions → its low-level controller (:mod:`larl.meta_actions`), no safety planner.

Each returns an :class:`Actuation`: the control and what the step logs and the reward read (a
change started or aborted, an illegal request, the planner's diagnostics when there is one).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from larl.config import PlannerConfig
from larl.meta_actions import LANE_LEFT, LANE_RIGHT, META_ACTIONS, MetaActionController, MetaControllerConfig
from larl.planner.mpc_dcbf import MPCDCBFPlanner
from larl.planner.reference import ReferenceTracker
from larl.state import Control, TrafficState


@dataclass(frozen=True)
class Actuation:
    control: Control
    target_lane: int
    started_change: bool = False
    aborted_change: bool = False
    illegal: bool = False
    planner_aborted: bool = False
    status: str = "ok"
    solved: bool = True  # False: the planner found no solution (an "unsolvable" step)
    slack_lon: float = 0.0  # [m]
    slack_lat: float = 0.0  # [m]
    solve_time: float = 0.0  # [s]
    trajectory: np.ndarray | None = field(default=None, repr=False)  # the planner's (N+1, 4), if any


class PlannerActions:
    """Lateral decisions through the reference tracker and the MPC-DCBF planner."""

    names = ("left change", "lane keep", "right change")

    def __init__(self, config: PlannerConfig) -> None:
        self.config = config
        self.planner = MPCDCBFPlanner(config)
        self.tracker = ReferenceTracker(config)
        self.limits = (config.a_min, config.a_max, config.steer_limit)

    @property
    def target_lane(self) -> int:
        return self.tracker.target_lane

    def reset(self, state: TrafficState) -> None:
        self.tracker.reset(state)
        self.planner.reset()

    def __call__(self, action: int, state: TrafficState) -> Actuation:
        ref = self.tracker.update(action, state)
        started = ref.started_change
        plan = self.planner.plan(state, ref)
        diag = plan.diagnostics
        if diag.aborted:  # the target lane is blocked: back to the origin lane
            ref = self.tracker.abort(state, illegal=ref.illegal, aborted_change=True)
        return Actuation(plan.control, self.tracker.target_lane, started, ref.aborted_change, ref.illegal,
                         diag.aborted, diag.status, diag.solved, diag.slack_lon, diag.slack_lat, diag.solve_time,
                         diag.trajectory)


class MetaActions:
    """highway-env's meta-actions through its low-level controller, without a planner."""

    names = tuple(META_ACTIONS)

    def __init__(self, planner: PlannerConfig, config: MetaControllerConfig | None = None) -> None:
        self.controller = MetaActionController(config)
        # the ego's own acceleration limits; highway-env's steering bound
        self.limits = (planner.a_min, planner.a_max, self.controller.config.max_steering)

    @property
    def target_lane(self) -> int:
        return self.controller.target_lane

    def reset(self, state: TrafficState) -> None:
        self.controller.reset(state)

    def __call__(self, action: int, state: TrafficState) -> Actuation:
        lane, before = state.lane_of(state.ego.y), self.controller.target_lane
        control = self.controller.act(action, state)
        after = self.controller.target_lane
        lateral = action in (LANE_LEFT, LANE_RIGHT)
        changing_before = before != lane
        return Actuation(control, after, started_change=after != before and not changing_before,
                         aborted_change=changing_before and after == lane, illegal=lateral and after == before,
                         status="meta-action")


ACTION_LAYERS = {"lateral": PlannerActions, "meta": MetaActions}
