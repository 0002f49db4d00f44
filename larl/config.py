"""Every constant of larl, once.

Table I of the LA-RL paper (``shared/paper/la-rl-paper.tex``) lives here with the paper's
symbols in the comments. Constants the paper does not give are marked ``# [choice]`` with a
one-line justification. All configs are frozen dataclasses; scenarios are looked up by name.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, replace

# --- vehicle geometry shared by the simulators (highway-env's Vehicle defaults) -------------
VEHICLE_LENGTH = 5.0  # [m]  also the paper's L (Table I)
VEHICLE_WIDTH = 2.0  # [m]
LANE_WIDTH = 4.0  # [m]  highway-env's StraightLane.DEFAULT_WIDTH
# [choice] a lane change is complete when the ego's centre is within this of the target lane's
# centre [m]; farther, a change is under way (TrafficState.changing)
LANE_REACHED_TOL = 0.3
CONTROL_STEP = 0.2  # Δt [s]: decisions and controls at 5 Hz (Table I)

# --- the ego's braking authority (the planner and both simulators use these) -------------------
# Emergency stops of ABS-equipped passenger cars on dry asphalt reach 8-9 m/s² (e.g. Greibe,
# "Braking distance, friction and behaviour", Trafitec 2007); UN Regulation No. 13-H requires a
# service brake to reach a mean fully developed deceleration of at least 6.43 m/s². 8 m/s²
# (0.82 g) is a modern car on a dry road, with a margin below the best measured.
EGO_MAX_DECELERATION = 8.0  # [m/s²]
EGO_MAX_ACCELERATION = 3.0  # [m/s²] highway-env's IDM comfort acceleration, also the ego's a_max
# Hydraulic brakes with brake assist reach full deceleration within ~0.2-0.3 s of the command
# (brake response plus build-up time, e.g. the Bosch Automotive Handbook). The rate bound lets the
# command swing over the whole input range [a_min, a_max] within one 0.2-s control step
# (55 m/s³), so it never binds before the brakes themselves would.
EGO_BRAKE_BUILDUP_RATE = (EGO_MAX_ACCELERATION + EGO_MAX_DECELERATION) / CONTROL_STEP  # [m/s³]

# --- the three lateral actions (Section IV-B) -------------------------------------------------
ACTION_LEFT, ACTION_KEEP, ACTION_RIGHT = 0, 1, 2
ACTION_NAMES = ("left change", "lane keep", "right change")


@dataclass(frozen=True)
class ScenarioConfig:
    """One traffic setting. Densities follow highway-env's ``vehicles_density``."""

    name: str
    lanes: int  # number of lanes [-]
    vehicles_density: float  # highway-env spacing ratio (1 = default spacing) [-]
    duration: float  # episode length [s]
    vehicles_count: int = 50  # background vehicles spawned at reset [-]; highway-v0's default
    simulation_frequency: int = 15  # simulator substeps per second [Hz]; highway-env's default
    policy_frequency: int = 5  # decisions and controls per second [Hz]: Δt = 0.2 s
    lane_width: float = LANE_WIDTH  # [m]
    seed: int | None = None

    def __post_init__(self) -> None:
        checks = {
            "lanes": self.lanes,
            "vehicles_density": self.vehicles_density,
            "duration": self.duration,
            "simulation_frequency": self.simulation_frequency,
            "policy_frequency": self.policy_frequency,
            "lane_width": self.lane_width,
        }
        for key, value in checks.items():
            if not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
                raise ValueError(f"scenario {self.name!r}: {key} must be a positive number, got {value!r}")
        if int(self.lanes) != self.lanes:
            raise ValueError(f"scenario {self.name!r}: lanes must be an integer, got {self.lanes!r}")
        if self.vehicles_count < 0:
            raise ValueError(f"scenario {self.name!r}: vehicles_count must be >= 0, got {self.vehicles_count!r}")
        if self.simulation_frequency % self.policy_frequency:
            raise ValueError(
                f"scenario {self.name!r}: simulation_frequency {self.simulation_frequency} must be a multiple "
                f"of policy_frequency {self.policy_frequency}"
            )

    @property
    def dt(self) -> float:
        """Control step Δt [s]."""
        return 1.0 / self.policy_frequency

    @property
    def steps(self) -> int:
        """Number of control steps in one episode."""
        return int(round(self.duration * self.policy_frequency))


def _scenario(lanes: int, density: float, duration: float) -> ScenarioConfig:
    return ScenarioConfig(name=f"lane-{lanes}-density-{density:.1f}", lanes=lanes, vehicles_density=density,
                          duration=duration)


# The paper's settings: three-lane low/medium/high (60 s) and the challenging ones (30 s).
SCENARIOS: dict[str, ScenarioConfig] = {
    s.name: s
    for s in (
        _scenario(3, 1.0, 60.0),
        _scenario(3, 2.0, 60.0),
        _scenario(3, 3.0, 60.0),
        _scenario(4, 2.0, 30.0),
        _scenario(5, 2.5, 30.0),
        _scenario(5, 3.0, 30.0),
    )
}


def get_scenario(name: str | ScenarioConfig, **overrides: object) -> ScenarioConfig:
    """Look up a named scenario (or pass a config through), applying field overrides."""
    if isinstance(name, ScenarioConfig):
        scenario = name
    elif name in SCENARIOS:
        scenario = SCENARIOS[name]
    else:
        raise ValueError(f"unknown scenario {name!r}; known: {', '.join(SCENARIOS)}")
    return replace(scenario, **overrides) if overrides else scenario


# --- highway-env's initial traffic (Vehicle.create_random; also placed this way in SUMO) ------
HIGHWAY_SPEED_LIMIT = 30.0  # [m/s] highway-env's lane speed limit (highway-v0)
HIGHWAY_ENV_MAX_SPEED = 40.0  # [m/s] highway-env's Vehicle.MAX_SPEED (its observation ranges; SUMO's ego maxSpeed)
INITIAL_SPEED_RANGE = (0.7 * HIGHWAY_SPEED_LIMIT, 0.8 * HIGHWAY_SPEED_LIMIT)  # [m/s] create_random's
EGO_INITIAL_SPEED = 25.0  # [m/s] highway-v0's ego
EGO_SPACING = 2.0  # [-] highway-v0's ``ego_spacing``


def expected_vehicle_gap(density: float, lanes: int, speed: float = sum(INITIAL_SPEED_RANGE) / 2.0) -> float:
    """Mean longitudinal spacing [m] between consecutive vehicles, all lanes together.

    highway-env's ``Vehicle.create_random`` places each new vehicle
    ``(1/density) · (12 + speed) · exp(−5/40 · lanes) · U(0.9, 1.1)`` ahead of the last one, with
    ``speed ~ U(INITIAL_SPEED_RANGE)``; ``speed`` [m/s] defaults to that range's mean.
    """
    return (12.0 + speed) / density * math.exp(-5.0 / 40.0 * lanes)


# --- failure analysis (larl/oracle.py, larl/taxonomy.py) ---------------------------------------
# [choice] the spawn oracle brakes in lane for this long [s]: the ego stops from 25 m/s at 8 m/s² in
# 3.1 s; 5 s covers the stop and the traffic ahead reacting to it
SPAWN_ORACLE_HORIZON = 5.0
# [choice] a collision partner moving laterally faster than this [m/s] is changing lanes (a cut-in):
# highway-env's and SUMO's lane keeping leave |vy| ≲ 0.1 m/s, their lane changes move at ~1-2 m/s
CUT_IN_LATERAL_SPEED = 0.3

# --- per-track metrics (larl/metrics.py) ---------------------------------------------------------
# [choice] the paper gives no TTC-score formula: a TTC above this [s] (or no closing leader) counts as this
TTC_CAP = 30.0
# [choice] a lane change back to the lane the previous one left within this [s] is a reversal (oscillation)
REVERSAL_WINDOW = 5.0
# [choice] the ego slower than this [m/s] (walking pace) stands: standing_time
STANDSTILL_SPEED = 1.0
# [choice] the failure taxonomy's two columns (larl/report.py): a failure within EARLY_FAILURE [s] on a
# survivable spawn would be the planner's, not the spawn's; a successful track whose ego stood for
# LONG_STAND [s] or more went nowhere
EARLY_FAILURE = 2.0
LONG_STAND = 10.0

# --- larl's gap-acceptance rule decider (larl/deciders.py, ``rule``) ------------------------------
@dataclass(frozen=True)
class RuleConfig:
    """When to overtake and which gap to accept. All [choice]: a rule baseline of larl's own."""

    lookahead: float = 40.0  # [m] bumper gap to the ego-lane leader that triggers an overtaking check
    front_gap: float = 30.0  # [m] free space needed ahead in the target lane (centre to centre)
    rear_gap: float = 15.0  # [m] free space needed behind in the target lane (centre to centre)


# --- the paper's rule-based baselines (larl/so_dm.py, larl/drb_fsm.py) --------------------------
@dataclass(frozen=True)
class SODMConfig:
    """SO-DM, "prioritize increasing speed while keeping safety in mind": a lane's utility is the
    speed it lets the ego reach, a change needs a safe gap. All [choice]: the paper gives no values."""

    horizon: float = 100.0  # [m] the look-ahead over which a lane's leader counts (the prompt's range)
    v_desired: float = HIGHWAY_SPEED_LIMIT  # [m/s] the speed it seeks
    min_gain: float = 2.0  # [m/s] a change must promise at least this much more speed (no dithering)
    front_time_gap: float = 1.0  # [s] the target lane's leader at least this far ahead at the ego's speed
    front_min_gap: float = 10.0  # [m] and at least this bumper gap
    rear_min_gap: float = 10.0  # [m] the target lane's follower at least this bumper gap behind
    rear_ttc: float = 3.0  # [s] and not closing in faster than this time to collision


@dataclass(frozen=True)
class DRBFSMConfig:
    """DRB-FSM, driving behaviours by state transitions: lane keep → prepare (a slower leader ahead,
    waiting for an acceptable gap) → change → lane keep. All [choice]: the paper gives no values."""

    lookahead: float = 50.0  # [m] a slower leader within this bumper gap makes it prepare a change
    speed_margin: float = 2.0  # [m/s] "slower": the leader drives this much below the ego and v_desired
    v_desired: float = HIGHWAY_SPEED_LIMIT  # [m/s]
    front_gap: float = 30.0  # [m] gap acceptance: the target lane's leader at least this bumper gap ahead
    rear_gap: float = 15.0  # [m] and its follower at least this bumper gap behind
    abort_rear_gap: float = 5.0  # [m] a follower closer than this during the change aborts it
    accept_time: float = 0.6  # [s] the gap must stay acceptable this long before the change starts
    prepare_timeout: float = 5.0  # [s] preparing longer than this returns to lane keep


# --- SUMO co-simulation (larl/sims/sumo.py, sumo_scenarios/) --------------------------------
SUMO_LANE_COUNTS = (3, 4, 5)  # networks built by `make sumo-networks`


@dataclass(frozen=True)
class SumoConfig:
    """SUMO road, background traffic and simulation options; defaults mirror highway-env."""

    road_length: float = 10_000.0  # [m] as highway-env's straight road (≥ 60 s at 40 m/s many times over)
    lane_speed_limit: float = HIGHWAY_SPEED_LIMIT  # [m/s]
    edge_id: str = "highway"
    # background vehicles: SUMO's IDM with highway-env's IDMVehicle parameters
    accel: float = 3.0  # [m/s²] COMFORT_ACC_MAX
    decel: float = 5.0  # [m/s²] -COMFORT_ACC_MIN
    tau: float = 1.5  # [s] TIME_WANTED
    min_gap: float = 10.0 - VEHICLE_LENGTH  # [m] bumper gap; highway-env's DISTANCE_WANTED 10 m is centre-to-centre
    delta: float = 4.0  # [-] IDM acceleration exponent (highway-env draws it from U(3.5, 4.5))
    emergency_decel: float = 9.0  # [m/s²] SUMO's default
    lane_change_model: str = "LC2013"  # SUMO's own lane changing (highway-env: MOBIL)
    lane_change_duration: float = 2.0  # [s] [choice] continuous lane changes (highway-env's take ~2 s);
    # 0 = SUMO's instantaneous lane jump
    sigma: float = 0.0  # [-] driver imperfection: none (IDM has none; a traffic variant can choose Krauss/EIDM)
    step_length: float = 0.05  # [s] [choice] SUMO's step: its clock counts whole milliseconds, so
    # highway-env's 1/15 s would run as 0.067 s; 0.05 s divides Δt = 0.2 s exactly (4 sub-steps)
    extra_args: tuple[str, ...] = ()  # further `sumo` command-line options

    def __post_init__(self) -> None:
        for key in ("road_length", "lane_speed_limit", "accel", "decel", "tau", "delta", "emergency_decel",
                    "step_length"):
            value = getattr(self, key)
            if not math.isfinite(value) or value <= 0:
                raise ValueError(f"SumoConfig.{key} must be a positive number, got {value!r}")
        if self.min_gap < 0 or self.lane_change_duration < 0:
            raise ValueError(f"SumoConfig: min_gap and lane_change_duration must be >= 0: {self}")
        if self.sigma != 0:  # the default background is SUMO's IDM, which ignores sigma
            raise ValueError(f"SumoConfig.sigma = {self.sigma}: SUMO's IDM has no driver imperfection; choose a model "
                             "that has one (Krauss, EIDM) in a traffic variant's [drivers.sumo] (larl.variants)")


# --- reward (Section IV-A, Table I) ----------------------------------------------------------
@dataclass(frozen=True)
class RewardConfig:
    v_thre: float = 20.0  # v_thre: threshold velocity [m/s]
    v_max: float = HIGHWAY_SPEED_LIMIT  # v_max: maximum velocity on the highway [m/s] (30)
    r_exp: float = 0.4  # r_exp: exploration reward for a legal lane change (paid when it starts)
    # [choice] "lane changes too frequent that cause lateral oscillation" (Section IV-A) earn −r_exp: a
    # change that starts less than this [s] after the previous lateral move started (and every abort).
    # One change takes ~2.5 s (a lane width at the planner's yaw limit), so 8 s is a change plus 5 s in
    # the new lane, the window in which the metrics call a return a reversal; at most 7 changes in a
    # 60-s track earn +r_exp (the paper's Table IV reports 2-4).
    min_change_interval: float = 8.0  # [s]
    # [choice] the "larl-room" reward (beyond the paper, larl.reward.RoomReward) pays +r_exp only for a change toward
    # a lane with more room ahead, −r_exp for another (a needless lateral move): room is the bumper gap to the lane's
    # leader this long [s] on, at today's speeds (capped at perception_range), against the ego lane's. ~A change's
    # duration (~2.5 s, above) plus a step: where the ego would be behind once it has crossed.
    room_horizon: float = 3.0  # [s]
    # [choice] the "larl-flow" reward (beyond the paper, larl.reward.FlowReward) pays +r_exp only for a change the
    # larl-room reward pays (toward more room) into traffic no slower ahead than the ego lane's, by at most this
    # [m/s]: the flow is the mean speed vx of a lane's vehicles within perception_range ahead (none: v_max). 1 m/s:
    # ~60 m in a 60-s track, above a few-vehicle mean's noise at equal flows.
    flow_margin: float = 1.0  # [m/s]
    c_pos: float = 5.0  # c_pos: overtake constant when N_a grows
    c_neg: float = 0.5  # c_neg: overtake constant when N_a shrinks
    r_c: float = -2.0  # r_c: collision reward
    c_tl_lon: float = 0.2  # c_tl,lon: TTC/distance constant, target-lane leader
    c_el_lon: float = 0.2  # c_el,lon: TTC/distance constant, ego-lane leader
    c_nv_lat: float = 0.2  # c_nv,lat: TTC/distance constant, lateral neighbour
    c_min_dis: float = 0.2  # c_min,dis: minimum-distance constant
    # [choice] N_env counts the vehicles expected within ±perception_range of the ego.
    perception_range: float = 100.0  # [m]
    # [choice] floors keep 1/t and 1/d finite at contact; δ_scal clips what remains.
    ttc_floor: float = 0.1  # [s]
    distance_floor: float = 0.1  # [m]
    # [choice] δ_scal(R) = clip(R / bound, -1, 1); bound = |r_c| + |R_speed(v=0)| = 2 + 2 = 4,
    # the worst case of the bounded terms, so zero stays zero and ordering is kept within bounds.
    scale_bound: float = 4.0
    # highway-env's own reward for the "simple reward" ablation (highway-v0 defaults).
    simple_collision_reward: float = -1.0
    simple_right_lane_reward: float = 0.1
    simple_high_speed_reward: float = 0.4
    simple_speed_range: tuple[float, float] = (20.0, 30.0)  # [m/s]


# --- planner (Section IV-C, Table I) ---------------------------------------------------------
# [choice] the lateral barrier's candidates: vehicles whose centre is within this many lane widths of
# the ego's (the adjacent lanes, not the ones beyond)
LATERAL_CANDIDATE_LANES = 1.5


PULL_OUT = {"variant": "pull-out"}  # field metadata: a PlannerConfig parameter only the "pull-out" variant reads


@dataclass(frozen=True)
class PlannerConfig:
    variant: str = "slack"  # "slack" (paper), "less-slack" (ablation), "hard" (no slack)
    horizon: int = 10  # N: prediction horizon [steps]
    dt: float = CONTROL_STEP  # Δt: discrete time interval [s]
    wheelbase: float = VEHICLE_LENGTH  # L: vehicle length in the bicycle model [m]
    # [choice] "bicycle-cog": kinematic bicycle at the centre of mass with slip angle
    # β = atan(tan δ / 2), the model highway-env integrates (and the SUMO adapter integrates);
    # "bicycle-rear": the paper's Eq. (kinematic), rear-axle reference. tests/test_vehicle_model.py
    # measures the mismatch; the CoG model predicts the plant exactly, so it is the default.
    planning_model: str = "bicycle-cog"
    # [choice] Euler sub-steps per Δt in the prediction: 3 = highway-env's 15 Hz / 5 Hz, so the
    # planner's discrete model is the plant's own integration (one 0.2 s Euler step misses how the
    # heading turns *during* the step: ~3.6·δ m of lateral motion at 30 m/s, which made the ego
    # oscillate around the lane centre).
    substeps: int = 3
    q_u: tuple[float, float] = (0.05, 0.05)  # Q: weight on u = (a, δ)
    p_du: tuple[float, float] = (0.2, 0.2)  # P: weight on Δu (jerk, steering rate)
    r_x: tuple[float, float, float, float] = (0.0, 8.0, 0.1, 0.0)  # R: weight on x - x_ref, x = (x, y, v, ψ)
    s_terminal_yaw: float = 5.0  # S: terminal cost on the yaw ψ_N
    r_eps: tuple[float, float] = (10.0, 500.0)  # R_ε: quadratic slack weight (lon, lat)
    # [choice] exact-penalty linear slack weight: the quadratic R_ε alone lets a little slack
    # leak whenever a barrier is active; a linear term larger than the constraints' multipliers
    # keeps ε = 0 whenever the hard problem is feasible (slack is used only when it must be).
    r_eps_linear: tuple[float, float] = (1000.0, 1000.0)
    less_slack_scale: float = 0.1  # [choice] "less-slack" multiplies both slack weights by this
    gamma_lon: float = 0.8  # γ_h: longitudinal DCBF rate
    gamma_lat: float = 0.8  # γ_l: lateral DCBF rate
    # [choice] α: time headway in h_lon. 1.0 s (IDM's is 1.5 s) is the smallest tried that keeps the
    # ego collision-free behind a leader braking at 6 or 8 m/s² from 25 m/s with 30-50 m gaps
    # (0.6 s collided); tests/test_planner.py checks the 8 m/s² case.
    alpha: float = 1.0  # [s]
    # Barrier geometry from the bodies (Section IV-C's r_lon, r_lat, r_roi as margins beyond them):
    # h_lon = σ(x_i − x) − (l_i + l_e)/2 − α v − r_lon   (bumper to bumper, both actual lengths)
    # h_lat = σ(y − y_i) − (w_i + w_e)/2 − r_lat − |vy_i − vy_e|·Δt   (both widths; the last term
    #         covers the relative lateral motion of one control step, between two samples)
    # ROI:    |x − x_i| ≤ (l_i + l_e)/2 + r_roi   (longitudinal body overlap, plus a margin)
    # [choice] r_lon: bumper-to-bumper standstill gap, 2 m (SUMO's default minGap 2.5 m; a stopped
    # car leaves ~2 m to the one ahead).
    r_lon: float = 2.0  # [m]
    # [choice] r_lat: lateral body clearance, 0.3 m: two 2-m cars centred in adjacent 4-m lanes keep
    # 2 m apart, so the ego can still drive next to a vehicle (with the motion term at |Δvy| ≤ 8.5 m/s).
    r_lat: float = 0.3  # [m]
    # [choice] r_roi: the lateral barrier switches on 5 m before the bodies overlap longitudinally,
    # one control step at 25 m/s closing speed.
    r_roi: float = 5.0  # [m]
    # [choice] pull-out (the "pull-out" variant, beyond the paper). The steering, steering-rate and yaw bounds
    # below are sized for 25-30 m/s; at a crawl they hold an ego stopped behind a stopped vehicle in its lane
    # for good (scripted scenes with gaps of 2-20 m: never out; tests/test_planner.py's queue scene), where a
    # real car steers round. The variant bounds the lateral acceleration v²δ/L and the lateral speed v·ψ instead, so
    # both bounds grow as the speed falls (up to the caps; never below the fixed ones, which hold from
    # 20 m/s up), and the steering rate with the steering bound (full lock to centre in 0.2 s at any
    # speed); the bounds are taken at the speed of each solve. In lane keep a second barrier keeps the
    # bumper gap to each leader ≥ queue_gap (binding below (queue_gap − r_lon)/α = 6 m/s): it stops there,
    # room to steer out, instead of r_lon; during a lane change the leader's longitudinal barrier is released at
    # the steps the plan puts the ego's body beside it (clear by r_lat), as the lateral barrier is for
    # vehicles already beside it.
    # [m/s²] a comfortable lateral acceleration (0.05 rad gives 6.25 at 25 m/s)
    lateral_accel_max: float = field(default=4.0, metadata=PULL_OUT)
    lateral_speed_max: float = field(default=2.0, metadata=PULL_OUT)  # [m/s] a brisk change's (0.1 rad at 20 m/s)
    pull_out_steer_max: float = field(default=0.5, metadata=PULL_OUT)  # [rad] the steering cap, ~30° (highway-env: 60°)
    pull_out_yaw_max: float = field(default=0.5, metadata=PULL_OUT)  # [rad] the yaw cap
    # [m] a 5-m car turning at 0.5 rad is clear (2.3 m out) after ~5 m of travel
    queue_gap: float = field(default=8.0, metadata=PULL_OUT)
    # A step left without a solution (its QP, and an abort's, infeasible) is solved once more with the yaw bound
    # widened by yaw_retry_margin [rad]: the committed yaw the bound is widened to (a roll-out at constant speed)
    # can fall short of the linearised model's, which speeds up within the step, and the speed-dependent bound
    # tightens as the ego speeds up mid-change (short by 2·10⁻⁴ to 2·10⁻³ rad in the four pull-out tracks it
    # ended; 0.005 rad ≈ 0.3°). Steps that solve are unchanged.
    yaw_retry_margin: float = field(default=0.005, metadata=PULL_OUT)
    # [choice] cut-in anticipation: a vehicle whose body, moving at its current lateral velocity,
    # would enter a lane within this time [s] already counts as that lane's leader for the
    # longitudinal barrier (a changing vehicle counts in both lanes it straddles).
    cut_in_horizon: float = 1.0  # [s]
    v_min: float = 0.0  # speed limits [m/s]
    v_max: float = HIGHWAY_SPEED_LIMIT
    v_ref: float = HIGHWAY_SPEED_LIMIT  # reference speed [m/s]
    # [choice] yaw limit (part of X): 0.1 rad ≈ 3 m/s lateral speed at 30 m/s, a brisk but
    # ordinary lane change; widened per solve to |ψ_0| when the ego already exceeds it.
    yaw_max: float = 0.1  # [rad]
    a_min: float = -EGO_MAX_DECELERATION  # input limits [m/s²]
    a_max: float = EGO_MAX_ACCELERATION
    steer_max: float = 0.05  # [rad]; v²δ/L ≈ 6 m/s² of lateral acceleration at 25 m/s
    # input-rate limit |Δa| ≤ jerk_max·Δt [m/s³]: EGO_BRAKE_BUILDUP_RATE, so that no hard bound keeps
    # the ego from full braking within one control step from any state (a_max to a_min in one Δt);
    # comfort is the cost's job (P on Δu).
    jerk_max: float = EGO_BRAKE_BUILDUP_RATE
    steer_rate_max: float = 0.25  # |Δδ| ≤ steer_rate_max·Δt [rad/s]: full lock to centre in 0.2 s
    # [choice] obstacle prediction: constant acceleration estimated from the last two speeds,
    # clipped to what cars do; constant velocity alone reacts ~1 s late to a braking leader.
    obstacle_accel_min: float = -10.0  # [m/s²]
    obstacle_accel_max: float = 4.0  # [m/s²]
    # [choice] longitudinal barrier slots: the two nearest vehicles ahead in the ego's lane (the second
    # is a slower vehicle hidden behind the leader, revealed by a cut-out) and the target lane's nearest
    n_leaders: int = 3
    n_lateral: int = 4  # lateral barrier slots: nearest vehicles in adjacent lanes
    lane_reached_tol: float = LANE_REACHED_TOL  # [m] a lane change ends when |y − y_target| is below this
    # [choice] the planner aborts a lane change (returns to the origin lane) when continuing needs
    # more longitudinal slack than this [m] and a plan back to the origin lane needs less.
    abort_slack_tol: float = 0.05  # [m]
    # Fallback when the QP fails: brake in lane with a lateral PD law toward the lane centre.
    fallback_accel: float = -EGO_MAX_DECELERATION  # [m/s²]
    fallback_kp: float = 0.02  # [rad/m] steering per metre of lateral error
    fallback_kd: float = 0.3  # [rad/rad] steering per radian of heading error
    # [choice] DAQP (dense active set; exact, history-independent) solves the condensed QP fastest
    # here; "qpoases" and "osqp" stay selectable (make bench compares them).
    solver: str = "daqp"
    solver_eps: float = 1e-5  # OSQP absolute/relative tolerance
    solver_max_iter: int = 4000  # OSQP iteration cap

    def __post_init__(self) -> None:
        if self.variant not in PLANNER_VARIANTS:
            raise ValueError(f"unknown planner variant {self.variant!r}; known: {', '.join(PLANNER_VARIANTS)}")
        if self.planning_model not in PLANNING_MODELS:
            raise ValueError(f"unknown planning model {self.planning_model!r}; known: {', '.join(PLANNING_MODELS)}")

    @property
    def pulls_out(self) -> bool:
        """Whether the low-speed bounds and the queue gap of the "pull-out" variant apply."""
        return self.variant == "pull-out"

    def record(self) -> dict[str, object]:
        """The parameters that determine this variant's plans (the pull-out parameters only for that variant): an
        evaluation's configuration, so that a parameter another variant adds leaves this one's runs resumable."""
        values = asdict(self)
        return values if self.pulls_out else {k: v for k, v in values.items() if k not in PULL_OUT_PARAMETERS}

    def steer_bound(self, speed: float) -> float:
        """|δ| bound [rad] of a solve at the ego's ``speed`` [m/s]."""
        if not self.pulls_out:
            return self.steer_max
        return max(self.steer_max, min(self.pull_out_steer_max, self.lateral_accel_max * self.wheelbase
                                       / max(speed, 1e-3) ** 2))

    def steer_rate_bound(self, speed: float) -> float:
        """|δ̇| bound [rad/s] of a solve at the ego's ``speed`` [m/s]: the steering bound's full lock to
        centre always takes steer_max / steer_rate_max."""
        return self.steer_rate_max * self.steer_bound(speed) / self.steer_max

    def yaw_bound(self, speed: float) -> float:
        """|ψ| bound [rad] of a solve at the ego's ``speed`` [m/s] (before widening to the committed yaw)."""
        if not self.pulls_out:
            return self.yaw_max
        return max(self.yaw_max, min(self.pull_out_yaw_max, self.lateral_speed_max / max(speed, 1e-3)))

    @property
    def steer_limit(self) -> float:
        """The largest steering [rad] any solve allows (the simulators' actuator range)."""
        return self.steer_bound(0.0)

    @property
    def slack_weights(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """(quadratic, linear) slack weights after the variant's scaling."""
        scale = self.less_slack_scale if self.variant == "less-slack" else 1.0
        quad = tuple(w * scale for w in self.r_eps)
        lin = tuple(w * scale for w in self.r_eps_linear)
        return quad, lin  # type: ignore[return-value]


PLANNER_VARIANTS = ("slack", "less-slack", "hard", "pull-out")
# PlannerConfig's parameters that only the "pull-out" variant reads (the fields marked PULL_OUT)
PULL_OUT_PARAMETERS = tuple(f.name for f in fields(PlannerConfig) if f.metadata == PULL_OUT)
PLANNING_MODELS = ("bicycle-cog", "bicycle-rear")
REWARDS = ("larl", "simple", "larl-room", "larl-flow")  # larl.reward.REWARD_CLASSES
SIMULATORS = ("highway", "sumo")  # the first is the paper's: cross-simulator tables compare the others with it


def get_planner_config(variant: str = "slack", **overrides: object) -> PlannerConfig:
    """Planner config for a named variant."""
    return PlannerConfig(variant=variant, **overrides)  # type: ignore[arg-type]


# --- PPO (Table I and Section V-A) -------------------------------------------------------------
@dataclass(frozen=True)
class PPOConfig:
    learning_rate: float = 5e-4  # Section V-A
    batch_size: int = 32  # Section V-A
    gamma: float = 0.8  # γ: discount factor
    gae_lambda: float = 0.95  # λ: GAE coefficient
    clip_range: float = 0.2  # ε: surrogate clipping
    vf_coef: float = 0.5  # c1: value-function coefficient
    ent_coef: float = 0.0  # c2: entropy coefficient
    # [choice] not in the paper: rollout length per environment and epochs per update.
    n_steps: int = 256
    n_epochs: int = 10
    max_grad_norm: float = 0.5  # SB3's default


# [choice] LA-RL+ (beyond the paper, ``larl-plus``): the paper's γ = 0.8 is highway-env's customary
# discount for its 1-Hz decisions, a horizon of 1/(1 − γ) = 5 decisions = 5 s; at the paper's 5-Hz
# decisions it discounts a lane change's pay-off (the faster lane reached ~2.5 s = 12 decisions later)
# by 0.8^12 ≈ 0.07. The same 5-s horizon at Δt = CONTROL_STEP is γ = 0.8^Δt ≈ 0.956 per decision.
LONG_HORIZON_GAMMA = round(PPOConfig.gamma ** CONTROL_STEP, 3)

# [choice] LA-RL 1 Hz (beyond the paper, ``larl-1hz``, :mod:`larl.decision_period`): a lateral decision every
# second, lane keep in the 0.2-s planner steps between, so the paper's γ = 0.8 is again the 5-s horizon it is at
# highway-env's 1-Hz decisions. At 5 Hz a sampled policy (p(change) ~ 0.1 per decision) starts its next change
# ~2 s after the last ends, within min_change_interval, and PPO learns that changes cost (the larl-legal and
# larl-commit trainings, issue 16). Budget: the paper's driving time, 40,000 decisions × 0.2 s = 8,000 s, here
# 8,000 decisions (five planner steps each: ~1.8 decisions/s beside another job, ~75 min).
# 1 s is also highway-env's default policy_frequency, at which its reference scripts' agents decide (the RL
# baselines, larl.baselines).
SLOW_DECISION_PERIOD = round(1.0 / CONTROL_STEP)  # control steps per decision (1 s)
SLOW_DECISION_TIMESTEPS = round(40_000 * CONTROL_STEP)  # decisions in training (make train-1hz[-long]-<protocol>)
# [choice] LA-RL 1 Hz long (beyond the paper, ``larl-1hz-long``): LA-RL 1 Hz with a 10-s horizon, γ = 0.9 per 1-s
# decision. A change costs at once (~2.5 s in transit, the lateral TTC terms, −r_exp when too frequent) and pays
# once the ego has sped up behind the new lane's leader, ~3-5 s after the change at the planner's ~1-2 m/s²: γ = 0.8
# weighs that pay-off (5-10 s away) by 0.8^5..0.8^10 = 0.33..0.11, γ = 0.9 by 0.59..0.35. At γ = 0.8 two of the three
# training seeds learned to keep their lane (0.49 and 0.13 changes per 60-s track at low density; seed 0: 1.82).
SLOW_LONG_HORIZON_GAMMA = 0.9
# [choice] LA-RL 1 Hz 16k (beyond the paper, ``larl-1hz-16k``): LA-RL 1 Hz trained for twice its decisions. Its
# --timesteps SLOW_DECISION_TIMESTEPS train whole 256-decision rollouts, 8,192 decisions; seed 0's changes per track
# were still rising at the end (progress.csv). make train-1hz-16k-<protocol> continues LA-RL 1 Hz's shipped checkpoint
# of the same seed for 8,192 decisions more (Adam's moments restart: a shipped checkpoint holds none).
# decisions in training (16,384): twice those LA-RL 1 Hz's rollouts reach
SLOW_DOUBLE_BUDGET_TIMESTEPS = 2 * math.ceil(SLOW_DECISION_TIMESTEPS / PPOConfig.n_steps) * PPOConfig.n_steps
# A decision's reward over its control steps (larl.decision_period.DecisionPeriodEnv): "sum", LA-RL's (the paper's
# reward is defined per 0.2-s step, so a 1-s decision earns its five steps'), or "last", the reward of the state
# the decision led to, as highway-env's AbstractEnv.step computes it once per decision (the RL baselines').
DECISION_REWARDS = ("sum", "last")


# [choice] warm start (beyond the paper, ``larl.warm_start``): before PPO the actor-critic imitates a
# demonstrator decider on the training mix. The rule decider's overtakes earn the LA-RL reward more than
# lane keep (+4.7 per episode on 100 seeds, eval/results/reward_ranking_keep_rule.md) and meet the lane-change
# targets the PPO-only policies miss (Table IV: 2.3 changes per 60-s track, 11 % reversed), but it keeps its
# lane at 99 % of 5-Hz decisions (91 % on the challenging mix at 1 Hz, 96 % on the three-lane one): a plain fit
# never changes, so the keep decisions are subsampled to a tenth (at 1 Hz the fit then sees changes at a third to
# a half of its decisions; a third of the keeps, 0.3, and the greedy policy again never changes). Measured with
# these values, the actions fitted alone first (larl.warm_start._fit_epochs), on larl-1hz-flow-warm's shipped fits
# (their warm_start.json): on the challenging mix (~2,855 decisions, ~255 changes) seeds 0 / 1 / 2 take 64 / 45 /
# 91 % of the held-out left changes, keep 54 / 71 / 68 %, and no right change, held out or trained on; on the
# three-lane mix (5,884 decisions, 248 changes) the action loss sits at the labels' entropy for half the epochs
# and the fit takes 13 % of the held-out left changes, none of the right; 8 epochs at 3e-4 (the first setting,
# on the three-lane mix at 5 Hz) took none.
@dataclass(frozen=True)
class WarmStartConfig:
    episodes: int = 100  # demonstration episodes (~4 s each on the challenging mix at 1 Hz here: ~7 min)
    seed_offset: int = 1_000_000  # episode i is seeded seed + seed_offset + i: apart from the protocols' seeds
    keep_fraction: float = 0.1  # share of the demonstrator's lane-keep decisions kept (changes: all)
    epochs: int = 20  # passes over the kept decisions, of the actions' fit and then of the returns' (~1 s each)
    batch_size: int = PPOConfig.batch_size
    learning_rate: float = 1e-3  # Adam step size of both fits


# [choice] how ``--compile`` holds the frozen layers' weights: int8 (larl.policy.int8), the fastest
# of int8 / bf16 / int4 on the project's 2-core CPU (``make bench-policy``)
COMPILED_WEIGHTS = "int8"


# --- observation encoding --------------------------------------------------------------------
@dataclass(frozen=True)
class ObservationConfig:
    max_vehicles: int = 16  # K: nearest surrounding vehicles encoded in the observation
    prompt_range: float = 100.0  # [m] neighbours farther than this are "none" in the prompt


@dataclass(frozen=True)
class EnvConfig:
    """Everything one LARL environment needs."""

    scenario: ScenarioConfig
    simulator: str = "highway"
    reward: str = "larl"
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    reward_config: RewardConfig = field(default_factory=RewardConfig)
    observation: ObservationConfig = field(default_factory=ObservationConfig)

    def __post_init__(self) -> None:
        if self.simulator not in SIMULATORS:
            raise ValueError(f"unknown simulator {self.simulator!r}; known: {', '.join(SIMULATORS)}")
        if self.reward not in REWARDS:
            raise ValueError(f"unknown reward {self.reward!r}; known: {', '.join(REWARDS)}")
