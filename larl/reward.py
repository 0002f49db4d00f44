"""The LA-RL reward (Section IV-A) and highway-env's default reward for the ablation.

    R = δ_scal(R_efficiency + R_safety) · δ_road
    R_efficiency = R_speed + R_exploration + R_overtake
    R_safety     = R_collision + R_lon.ttc + R_lat.ttc + R_distance

Definitions fixed here where the paper leaves them open (each marked in config.py):

- speed v_e,t is the ego's velocity along the road, vx [m/s];
- "leader" of a lane: nearest vehicle ahead whose centre is in that lane; the target-lane
  terms apply only while a lane change is under way (target lane ≠ ego lane);
- longitudinal gap d = x_i − x_e − (l_i + l_e)/2 [m] (bumper to bumper), TTC t = d / (v_e − v_i)
  while closing, else the term is 0;
- lateral neighbour "nv": nearest vehicle in an adjacent lane within the region of interest
  |x − x_i| ≤ r_roi (the planner's), lateral gap d = |y − y_i| − (w_i + w_e)/2, TTC from the
  lateral closing speed;
- d_min: smallest centre-to-centre distance to any vehicle [m];
- t and d are floored at ttc_floor / distance_floor so the terms stay finite at contact;
- N_a,t: vehicles behind the ego (x_i < x_e); N_env: vehicles the scenario's density puts
  within ±perception_range of the ego (via highway-env's spacing formula);
- δ_scal(R) = clip(R / scale_bound, −1, 1);
- R_exploration is paid for a lane change that *starts* (a legal request, :mod:`larl.planner.reference`),
  not for requests that change nothing (a request while a change is under way continues it). It is
  negative, −r_exp, for the lateral oscillation the paper discourages: a change that starts less than
  ``min_change_interval`` after the previous lateral move (a change or an abort) started, and every
  abort of a change under way (by the opposite action or by the planner: a reversal). A policy that
  asks for a change at every step therefore earns at most what one change earns.
- the "larl-room" reward (beyond the paper, :class:`RoomReward`): the same, except that a change earns +r_exp only
  when it heads for a lane with more room ahead than the ego's (:func:`lane_room`); a change toward no more room is
  a needless lateral move and earns −r_exp, as an oscillating one (whose penalties stay), so exploration pays for the
  changes a driver makes to get on and charges the others.
- the "larl-flow" reward (beyond the paper, :class:`FlowReward`): the room reward, except that a change toward more
  room into slower traffic ahead (:func:`lane_flow`, the mean speed of the lane's vehicles within perception range)
  earns −r_exp: a gap now with slower traffic beyond it is no reason to change.

:class:`LARLReward` and :class:`SimpleReward` hold a reward's per-episode state; ``REWARD_CLASSES``
maps the names ``EnvConfig.reward`` accepts to them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from larl.config import RewardConfig, ScenarioConfig, expected_vehicle_gap
from larl.state import TrafficState, VehicleState

LARL_COMPONENTS = ("speed", "exploration", "overtake", "collision", "lon_ttc", "lat_ttc", "distance")


def n_env(scenario: ScenarioConfig, config: RewardConfig) -> float:
    """N_env: vehicles expected within ±perception_range of the ego at the scenario's density."""
    window = 2.0 * config.perception_range
    return max(1.0, min(float(scenario.vehicles_count), window / expected_vehicle_gap(scenario.vehicles_density,
                                                                                      scenario.lanes)))


def vehicles_behind(state: TrafficState) -> int:
    """N_a: number of vehicles the ego is ahead of."""
    return sum(1 for v in state.others if v.x < state.ego.x)


def longitudinal_gap_ttc(ego: VehicleState, leader: VehicleState) -> tuple[float, float]:
    """(bumper gap [m], TTC [s]; inf when not closing) between ``ego`` and a ``leader`` ahead."""
    gap = leader.x - ego.x - 0.5 * (leader.length + ego.length)
    closing = ego.vx - leader.vx
    return gap, (max(gap, 0.0) / closing if closing > 0 else math.inf)


def _lateral_neighbour(state: TrafficState, r_roi: float) -> tuple[float, float] | None:
    """(lateral gap [m], lateral TTC [s]) to the nearest adjacent-lane vehicle within the ROI."""
    ego, best = state.ego, None
    for v in state.others:
        lane_offset = abs(state.lane_of(v.y) - state.lane_of(ego.y))
        if lane_offset != 1 or abs(v.x - ego.x) > r_roi:
            continue
        gap = abs(v.y - ego.y) - 0.5 * (v.width + ego.width)
        closing = (v.vy - ego.vy) * (1.0 if ego.y > v.y else -1.0)  # > 0 when approaching
        ttc = max(gap, 0.0) / closing if closing > 0 else math.inf
        if best is None or gap < best[0]:
            best = (gap, ttc)
    return best


@dataclass(frozen=True)
class Transition:
    """One control step as the rewards see it."""

    prev: TrafficState
    state: TrafficState
    collision: bool
    on_road: bool
    started_change: bool = False  # the action started a legal lane change
    aborted_change: bool = False  # the change under way was turned back (by the action or the planner)


def within_interval(time: float, last_move: float, interval: float) -> bool:
    """Whether a lateral move at ``time`` [s] starts less than ``interval`` [s] after the previous one (``last_move``
    [s]): R_exploration's "too frequent" (and :class:`larl.decision_period.LateralDwell`'s hold)."""
    return time - last_move < interval


def lane_room(state: TrafficState, lane: int, config: RewardConfig) -> float:
    """The room ahead of the ego in ``lane`` [m]: the bumper gap to the lane's leader (by occupancy) ``room_horizon``
    seconds on at today's speeds, capped at ``perception_range`` (no leader: the cap)."""
    leader = state.leader(lane, occupancy=True)
    if leader is None:
        return config.perception_range
    gap, _ = longitudinal_gap_ttc(state.ego, leader)
    return min(config.perception_range, gap + config.room_horizon * (leader.vx - state.ego.vx))


def toward_room(state: TrafficState, config: RewardConfig) -> bool:
    """Whether the ego's target lane has more room ahead (:func:`lane_room`) than the lane it is in."""
    return lane_room(state, state.target_lane, config) > lane_room(state, state.lane_of(state.ego.y), config)


def lane_flow(state: TrafficState, lane: int, config: RewardConfig) -> float:
    """The flow ahead of the ego in ``lane`` [m/s]: the mean speed vx of the vehicles (by occupancy) whose centre is
    ahead of the ego's by at most ``perception_range``; ``v_max`` when there are none (a free lane)."""
    ahead = [v.vx for v in state.vehicles_ahead(lane, occupancy=True) if v.x - state.ego.x <= config.perception_range]
    return sum(ahead) / len(ahead) if ahead else config.v_max


def toward_flow(state: TrafficState, config: RewardConfig) -> bool:
    """Whether the ego's target lane has more room ahead (:func:`toward_room`) and its traffic ahead
    (:func:`lane_flow`) is no slower than the ego lane's by more than ``flow_margin``."""
    ego_lane = state.lane_of(state.ego.y)
    return toward_room(state, config) and (
        lane_flow(state, state.target_lane, config) >= lane_flow(state, ego_lane, config) - config.flow_margin)


class ExplorationTerm:
    """R_exploration over an episode: +r_exp when a lane change starts, −r_exp when it oscillates.
    ``too_soon``: whether the last step's change started within ``min_change_interval`` of the previous move."""

    def __init__(self, config: RewardConfig) -> None:
        self.config = config
        self.reset()

    def reset(self) -> None:
        self._last_move = -math.inf  # [s] start of the last lateral move (a change or an abort)
        self.too_soon = False

    def __call__(self, time: float, started_change: bool, aborted_change: bool, paid: bool = True) -> float:
        """The term for a step ending at ``time`` [s] (a change may start and be aborted in one step);
        ``paid``: whether a change started in time earns +r_exp rather than −r_exp (the "larl-room" reward: only
        toward more room)."""
        value, r_exp = 0.0, self.config.r_exp
        self.too_soon = started_change and within_interval(time, self._last_move, self.config.min_change_interval)
        if started_change:
            value += r_exp if paid and not self.too_soon else -r_exp
            self._last_move = time
        if aborted_change:
            value -= r_exp
            self._last_move = time
        return value


def larl_components(prev: TrafficState, state: TrafficState, collision: bool, exploration: float,
                    config: RewardConfig, n_env_value: float, r_roi: float) -> dict[str, float]:
    """The named LA-RL reward components for the transition ``prev → state``; ``exploration`` is
    R_exploration (:class:`ExplorationTerm`: it depends on the episode's earlier changes)."""
    ego = state.ego
    speed = (ego.vx - config.v_thre) / abs(config.v_max - config.v_thre)
    delta_ahead = vehicles_behind(state) - vehicles_behind(prev)
    c_o = config.c_pos if delta_ahead > 0 else config.c_neg
    overtake = c_o * delta_ahead / n_env_value

    def inverse(value: float, floor: float) -> float:
        return 1.0 / max(value, floor) if math.isfinite(value) else 0.0

    lon_ttc = distance = 0.0
    lanes = [(state.lane_of(ego.y), config.c_el_lon)]
    if state.target_lane != lanes[0][0]:
        lanes.append((state.target_lane, config.c_tl_lon))
    for lane, c in lanes:
        leader = state.leader(lane)
        if leader is not None:
            gap, ttc = longitudinal_gap_ttc(ego, leader)
            lon_ttc -= c * inverse(ttc, config.ttc_floor)
            distance -= c * inverse(gap, config.distance_floor)
    lat_ttc = 0.0
    neighbour = _lateral_neighbour(state, r_roi)
    if neighbour is not None:
        lat_gap, lat_t = neighbour
        lat_ttc = -config.c_nv_lat * inverse(lat_t, config.ttc_floor)
        distance -= config.c_nv_lat * inverse(lat_gap, config.distance_floor)
    if state.others:
        d_min = min(math.hypot(v.x - ego.x, v.y - ego.y) for v in state.others)
        distance -= config.c_min_dis * inverse(d_min, config.distance_floor)
    return {"speed": speed, "exploration": exploration, "overtake": overtake,
            "collision": config.r_c if collision else 0.0, "lon_ttc": lon_ttc, "lat_ttc": lat_ttc,
            "distance": distance}


def larl_reward(components: dict[str, float], on_road: bool, config: RewardConfig) -> float:
    """R = δ_scal(Σ components) · δ_road."""
    total = sum(components[name] for name in LARL_COMPONENTS)
    return min(max(total / config.scale_bound, -1.0), 1.0) * (1.0 if on_road else 0.0)


def simple_components(state: TrafficState, collision: bool, on_road: bool, config: RewardConfig) -> dict[str, float]:
    """highway-env's ``HighwayEnv._rewards`` computed from a ``TrafficState``."""
    ego = state.ego
    forward_speed = ego.speed * math.cos(ego.heading)
    low, high = config.simple_speed_range
    return {"collision_reward": float(collision),
            "right_lane_reward": ego.lane / max(state.lanes - 1, 1),
            "high_speed_reward": min(max((forward_speed - low) / (high - low), 0.0), 1.0),
            "on_road_reward": float(on_road)}


def simple_reward(components: dict[str, float], config: RewardConfig) -> float:
    """highway-env's normalised default reward (``normalize_reward=True``)."""
    total = (config.simple_collision_reward * components["collision_reward"]
             + config.simple_right_lane_reward * components["right_lane_reward"]
             + config.simple_high_speed_reward * components["high_speed_reward"])
    low = config.simple_collision_reward
    high = config.simple_high_speed_reward + config.simple_right_lane_reward
    return (total - low) / (high - low) * components["on_road_reward"]


class LARLReward:
    """The paper's reward: per step, its named components and R."""

    def __init__(self, config: RewardConfig, scenario: ScenarioConfig, r_roi: float) -> None:
        self.config, self.r_roi = config, r_roi
        self.n_env = n_env(scenario, config)
        self.exploration = ExplorationTerm(config)

    def reset(self) -> None:
        self.exploration.reset()

    @property
    def too_soon(self) -> bool:
        """Whether the last step's change started too soon after the previous lateral move (−r_exp)."""
        return self.exploration.too_soon

    def pays(self, t: Transition) -> bool:
        """Whether a change that starts in ``t`` (in time) earns +r_exp: every one does."""
        return True

    def __call__(self, t: Transition) -> tuple[dict[str, float], float]:
        exploration = self.exploration(t.state.time, t.started_change, t.aborted_change, self.pays(t))
        components = larl_components(t.prev, t.state, t.collision, exploration, self.config, self.n_env, self.r_roi)
        return components, larl_reward(components, t.on_road, self.config)


class RoomReward(LARLReward):
    """The "larl-room" reward (beyond the paper): LA-RL's, with R_exploration +r_exp only for changes toward more
    room (:func:`toward_room`), −r_exp for the others. A change the planner refuses at once (started and aborted in
    one step, so the target lane is the ego's own again) is one of those, and its abort costs −r_exp more: −2 r_exp,
    where LA-RL's reward nets 0."""

    def pays(self, t: Transition) -> bool:
        return not t.started_change or toward_room(t.state, self.config)


class FlowReward(LARLReward):
    """The "larl-flow" reward (beyond the paper): :class:`RoomReward`'s, with a change toward more room into slower
    traffic ahead charged too (:func:`toward_flow`); a change the planner refuses at once costs −2 r_exp here too."""

    def pays(self, t: Transition) -> bool:
        return not t.started_change or toward_flow(t.state, self.config)


class SimpleReward:
    """highway-env's default reward (the "simple reward" ablation)."""

    too_soon = False  # no change is too soon for it

    def __init__(self, config: RewardConfig, scenario: ScenarioConfig, r_roi: float) -> None:
        self.config = config

    def reset(self) -> None:
        pass

    def __call__(self, t: Transition) -> tuple[dict[str, float], float]:
        components = simple_components(t.state, t.collision, t.on_road, self.config)
        return components, simple_reward(components, self.config)


# by EnvConfig.reward (config.REWARDS)
REWARD_CLASSES = {"larl": LARLReward, "simple": SimpleReward, "larl-room": RoomReward, "larl-flow": FlowReward}
