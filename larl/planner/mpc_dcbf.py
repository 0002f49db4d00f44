"""Safety-critical planner: MPC with discrete control barrier functions and slack (Section IV-C).

The QP (Eq. optimization), built once per planner with CasADi and solved every step:

    min  Σ_k ‖u_k‖²_Q + ‖u_k − u_{k−1}‖²_P + ‖x_{k+1} − x_ref‖²_R  +  S ψ_N²  +  εᵀR_ε ε + ρᵀε
    s.t. x_{k+1} = Ā_k x_k + B̄_k u_k + C̄_k                 (model linearised at the operating point)
         h_lon(x_{k+1}) − (1 − γ_h) h_lon(x_k) ≥ −ε_lon       (leader in ego lane and target lane)
         h_lat(x_{k+1}) − (1 − γ_l) h_lat(x_k) ≥ −ε_lat       (adjacent vehicles in the region of interest)
         x ∈ X, u ∈ U, Δu ∈ U_d,  ε ≥ 0   (ε = 0 for the "hard" variant)

with x = (x, y, v, ψ), u = (a, δ) and barriers from the bodies' real geometry:
h_lon = σ(x_i − x) − (l_i + l_e)/2 − α v − r_lon (bumper to bumper, both lengths),
h_lat = σ(y − y_i) − (w_i + w_e)/2 − r_lat − |vy_i − vy_e| Δt (both widths, plus the relative
lateral motion of one control step), active while |x − x_i| ≤ (l_i + l_e)/2 + r_roi.
Each vehicle's distance r_i (the terms after σ(·) but α v) is a parameter of its barrier slot.
The barrier inequality is the paper's Δh + γh ≥ ε written with a non-negative relaxation
ε := −ε_paper, so ε ≥ 0 is the amount by which safety is relaxed. The signs σ of the absolute
values are fixed *outside* the solver from the current relative position (CasADi's ``fabs``
inside a QP would silently linearise at the initial guess), so every barrier is linear.
Obstacles move with constant longitudinal acceleration (estimated from their last two
observed speeds, stopping at zero speed) and constant lateral velocity over the horizon.
The states are eliminated (condensed QP, 2N + 2 variables) and DAQP, a dense active-set QP
solver, solves it. The operating point of the linearisation is the previous plan shifted by
one step (or a constant-speed roll-out); the prediction integrates the plant's own Euler
sub-steps. The yaw limit |ψ| ≤ ψ_max belongs to the state limits X; each solve widens it to the yaw the
ego has committed to (the pull-out variant solves an infeasible step once more with it widened a little more).

The "pull-out" variant (beyond the paper; :class:`larl.config.PlannerConfig`) takes the steering,
steering-rate and yaw bounds of each solve from the ego's speed (bounds on the lateral acceleration and
the lateral speed: they grow below 20 m/s), adds a second longitudinal barrier in lane keep that stops
the ego ``queue_gap`` behind its leader, and during a lane change releases a leader's barrier at the steps
the plan puts the ego's body beside it: an ego stopped behind a stopped vehicle can steer round it.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import time
from dataclasses import dataclass, field
from typing import NamedTuple

import casadi as ca
import numpy as np

from larl.config import LATERAL_CANDIDATE_LANES, PlannerConfig
from larl.planner.reference import Reference
from larl.state import Control, TrafficState, VehicleState
from larl.vehicle_model import derivative, slip_angle

NX, NU = 4, 2  # state (x, y, v, ψ), input (a, δ)


@dataclass(frozen=True)
class QPLayout:
    """Offsets of the decision vector z = [U_0..U_{N−1}, ε] and of the parameter vector p.

    The QP is *condensed*: the states X_1..X_N are eliminated through the linearised dynamics,
    leaving 2N + 2 decision variables (a small dense QP that an active-set solver handles fast).
    """

    horizon: int
    n_leaders: int
    n_lateral: int

    @property
    def n_z(self) -> int:
        return NU * self.horizon + 2

    def u_index(self, k: int) -> slice:  # k = 0..N−1
        return slice(NU * k, NU * (k + 1))

    @property
    def eps_index(self) -> slice:
        return slice(self.n_z - 2, self.n_z)

    # constraint rows g: per step k, (Δa, Δδ, v, ψ); then the barriers
    STEP_ROWS = ("du_accel", "du_steer", "speed", "yaw")

    def step_rows(self, name: str) -> np.ndarray:
        """Rows of g of the per-step constraint ``name`` (one of STEP_ROWS), k = 0..N−1 (bounds set per solve)."""
        return np.arange(self.horizon) * len(self.STEP_ROWS) + self.STEP_ROWS.index(name)

    @property
    def steer_columns(self) -> np.ndarray:
        """Entries of z holding the steering δ_k, k = 0..N−1."""
        return np.arange(self.horizon) * NU + 1

    # parameter vector: x0, u_prev, operating points, reference, leaders, lateral vehicles
    @property
    def leader_slot(self) -> int:
        """(sign, r_i, x_i,0..N, active_0..N−1, queue)"""
        return 2 * self.horizon + 4

    @property
    def lateral_slot(self) -> int:
        """(sign, r_i, y_i,0..N, mask_0..N−1)"""
        return 2 * self.horizon + 3

    @property
    def p_sizes(self) -> dict[str, int]:
        n = self.horizon
        return {"x0": NX, "u_prev": NU, "x_bar": NX * n, "u_bar": NU * n, "ref": 2,
                "leaders": self.n_leaders * self.leader_slot, "lateral": self.n_lateral * self.lateral_slot}

    @property
    def n_p(self) -> int:
        return sum(self.p_sizes.values())


@dataclass
class PlanDiagnostics:
    status: str  # solver's return status, or "fallback: ..." when the fallback was applied
    solved: bool
    slack_lon: float  # ε_lon ≥ 0 [m]
    slack_lat: float  # ε_lat ≥ 0 [m]
    solve_time: float  # wall time of the QP call [s]
    cost: float
    n_leaders: int  # active longitudinal barriers
    n_lateral: int  # active lateral barriers
    trajectory: np.ndarray = field(repr=False)  # (N+1, 4) planned (x, y, v, ψ)
    aborted: bool = False  # the planner aborted the lane change under way (target lane blocked)


@dataclass
class _Solution:
    """One QP solve, before the planner keeps it."""

    args: dict  # the solver's arguments (p, bounds, primal warm start)
    z: np.ndarray
    lam_g: np.ndarray
    cost: float
    status: str
    solved: bool
    solve_time: float  # [s]
    n_leaders: int
    n_lateral: int

    @property
    def slack_lon(self) -> float:
        return float(max(self.z[-2], 0.0)) if self.solved else math.inf

    @property
    def slack_lat(self) -> float:
        return float(max(self.z[-1], 0.0)) if self.solved else math.inf


@dataclass
class Plan:
    control: Control
    diagnostics: PlanDiagnostics


def _linearised_step(model: str, wheelbase: float, dt: float, substeps: int):
    """CasADi function (x̄, ū) → (Ā, B̄, C̄): the Euler-discretised step x⁺ = F(x, u) over Δt
    (``substeps`` Euler sub-steps, u held), linearised at (x̄, ū): x⁺ ≈ Ā x + B̄ u + C̄."""
    xs, us = ca.SX.sym("x", NX), ca.SX.sym("u", NU)
    x_next = xs
    for _ in range(substeps):
        x_next = x_next + dt / substeps * ca.vertcat(*derivative(model, x_next, us, wheelbase, lib=ca))
    a_bar, b_bar = ca.jacobian(x_next, xs), ca.jacobian(x_next, us)
    c_bar = x_next - a_bar @ xs - b_bar @ us
    return ca.Function("linearise", [xs, us], [a_bar, b_bar, c_bar])


class CondensedQP(NamedTuple):
    """The symbolic condensed QP: min f(z; p) s.t. lbg ≤ g(z; p) ≤ ubg, lbz ≤ z ≤ ubz."""

    z: ca.SX  # decision variables (inputs per step, slacks)
    p: ca.SX  # parameters (state, reference, linearisation, barrier slots)
    f: ca.SX  # cost
    g: ca.SX  # constraint rows: Δa, Δδ, v, ψ per step, then the barriers
    lbg: np.ndarray
    ubg: np.ndarray
    lbz: np.ndarray
    ubz: np.ndarray
    states: ca.SX  # the (N+1)×4 predicted states as functions of (z, p)
    layout: QPLayout

    @property
    def problem(self) -> dict:
        """CasADi's problem dictionary (``qpsol``/``nlpsol``)."""
        return {"x": self.z, "p": self.p, "f": self.f, "g": self.g}


def _dcbf_rows(h: list, masks: list, gamma: float, eps: ca.SX) -> list:
    """The relaxed discrete barrier rows mask_k·(h_k+1 − (1 − γ) h_k) + ε ≥ 0, k = 0..N−1, of one barrier
    h_0..h_N (a mask of 0 switches a step's row off)."""
    return [masks[k] * (h[k + 1] - (1 - gamma) * h[k]) + eps for k in range(len(h) - 1)]


def build_qp(config: PlannerConfig) -> CondensedQP:
    """The symbolic condensed QP of ``config`` (bounds as numpy arrays)."""
    n = config.horizon
    layout = QPLayout(n, config.n_leaders, config.n_lateral)
    z, p = ca.SX.sym("z", layout.n_z), ca.SX.sym("p", layout.n_p)
    parts, offset = {}, 0
    for name, size in layout.p_sizes.items():
        parts[name] = p[offset:offset + size]
        offset += size
    linearise = _linearised_step(config.planning_model, config.wheelbase, config.dt, config.substeps)
    q_u, p_du, r_x = (ca.diag(ca.DM(w)) for w in (config.q_u, config.p_du, config.r_x))
    (rq_lon, rq_lat), (rl_lon, rl_lat) = config.slack_weights
    rate = [config.jerk_max * config.dt, config.steer_rate_max * config.dt]

    u_prev = parts["u_prev"]
    x_ref = ca.vertcat(0, parts["ref"][0], parts["ref"][1], 0)
    eps = z[layout.eps_index]
    cost = rq_lon * eps[0] ** 2 + rq_lat * eps[1] ** 2 + rl_lon * eps[0] + rl_lat * eps[1]
    g, lbg, ubg = [], [], []
    xs = [parts["x0"]]
    for k in range(n):
        u = z[layout.u_index(k)]
        a_bar, b_bar, c_bar = linearise(parts["x_bar"][NX * k:NX * (k + 1)], parts["u_bar"][NU * k:NU * (k + 1)])
        x_next = a_bar @ xs[-1] + b_bar @ u + c_bar
        du = u - u_prev
        g += [du, x_next[2], x_next[3]]  # QPLayout.STEP_ROWS: input rate, speed limits, yaw limits (per call)
        lbg += [-rate[0], -rate[1], config.v_min, -config.yaw_max]
        ubg += [rate[0], rate[1], config.v_max, config.yaw_max]
        err = ca.vertcat(0, x_next[1:] - x_ref[1:])  # R_x has no weight on x
        cost += ca.bilin(q_u, u, u) + ca.bilin(p_du, du, du) + ca.bilin(r_x, err, err)
        xs.append(x_next)
        u_prev = u
    cost += config.s_terminal_yaw * xs[-1][3] ** 2

    # longitudinal barriers: slot j = (sign, r_i, x_i,0..N, active_0..N−1, queue)
    leaders, barriers = parts["leaders"], []
    for j in range(config.n_leaders):
        base = j * layout.leader_slot
        sign, r_i = leaders[base], leaders[base + 1]
        h = [sign * (leaders[base + 2 + k] - xs[k][0]) - config.alpha * xs[k][2] - r_i for k in range(n + 1)]
        barriers += _dcbf_rows(h, [leaders[base + n + 3 + k] for k in range(n)], config.gamma_lon, eps[0])
        if config.pulls_out:  # the queue gap: h_q = h + α v − (queue_gap − r_lon), where the queue flag is set
            h_queue = [h[k] + config.alpha * xs[k][2] - (config.queue_gap - config.r_lon) for k in range(n + 1)]
            barriers += _dcbf_rows(h_queue, [leaders[base + 2 * n + 3]] * n, config.gamma_lon, eps[0])
    # lateral barriers: slot j = (sign, r_i, y_i,0..N, mask_0..N−1); the mask encodes the ROI test
    lateral = parts["lateral"]
    for j in range(config.n_lateral):
        base = j * layout.lateral_slot
        sign, r_i = lateral[base], lateral[base + 1]
        h = [sign * (xs[k][1] - lateral[base + 2 + k]) - r_i for k in range(n + 1)]
        barriers += _dcbf_rows(h, [lateral[base + n + 3 + k] for k in range(n)], config.gamma_lat, eps[1])
    g += barriers
    lbg += [0.0] * len(barriers)
    ubg += [math.inf] * len(barriers)

    lbz, ubz = np.empty(layout.n_z), np.empty(layout.n_z)
    for k in range(n):
        lbz[layout.u_index(k)] = (config.a_min, -config.steer_max)
        ubz[layout.u_index(k)] = (config.a_max, config.steer_max)
    lbz[layout.eps_index] = 0.0
    ubz[layout.eps_index] = 0.0 if config.variant == "hard" else np.inf
    return CondensedQP(z, p, cost, ca.vertcat(*g), np.array(lbg), np.array(ubg), lbz, ubz, ca.horzcat(*xs).T, layout)


# ---------------------------------------------------------------- obstacle selection
def roi_half_length(ego: VehicleState, other: VehicleState, config: PlannerConfig) -> float:
    """|x − x_i| [m] below which the lateral barrier to ``other`` is active: the bodies'
    longitudinal half extents plus r_roi."""
    return ego.half_extent_x + other.half_extent_x + config.r_roi


def lateral_distance(ego: VehicleState, other: VehicleState, config: PlannerConfig) -> float:
    """r_i of the lateral barrier [m]: both half widths, r_lat, and the relative lateral motion of
    one control step."""
    return ego.half_extent_y + other.half_extent_y + config.r_lat + abs(other.vy - ego.vy) * config.dt


def longitudinal_distance(ego: VehicleState, other: VehicleState, config: PlannerConfig) -> float:
    """r_i of the longitudinal barrier [m]: both half lengths plus the bumper gap r_lon."""
    return ego.half_extent_x + other.half_extent_x + config.r_lon


def lateral_candidates(state: TrafficState, config: PlannerConfig) -> list[VehicleState]:
    """Vehicles beside the ego (bodies clear of each other laterally, in the adjacent lanes) that may
    enter the region of interest within the horizon."""
    ego, closing = state.ego, config.horizon * config.dt * (config.v_max - config.v_min)
    near = [v for v in state.others
            if ego.half_extent_y + v.half_extent_y <= abs(v.y - ego.y) <= LATERAL_CANDIDATE_LANES * state.lane_width
            and abs(v.x - ego.x) <= roi_half_length(ego, v, config) + closing]
    return sorted(near, key=lambda v: (abs(v.x - ego.x), v.id))[:config.n_lateral]


def qp_solver(qp: CondensedQP, config: PlannerConfig) -> ca.Function:
    """A CasADi ``qpsol`` for ``qp`` with the solver ``config`` names, built and called once (silently:
    qpOASES prints a licence banner on construction and first call)."""
    with _quiet_stdout():
        solver = ca.qpsol("mpc_dcbf", config.solver, qp.problem, {"error_on_fail": False, **_solver_options(config)})
        solver(p=np.zeros(qp.layout.n_p), lbx=qp.lbz, ubx=qp.ubz, lbg=qp.lbg, ubg=qp.ubg)
    return solver


def _solver_options(config: PlannerConfig) -> dict:
    """Options for the QP solver named in the config (DAQP default; qpOASES, OSQP selectable)."""
    if config.solver == "daqp":
        return {}
    if config.solver == "qpoases":
        return {"printLevel": "none", "sparse": True}
    if config.solver == "osqp":
        eps = config.solver_eps
        return {"warm_start_primal": True, "warm_start_dual": True,
                "osqp": {"eps_abs": eps, "eps_rel": eps, "max_iter": config.solver_max_iter, "polish": True,
                         "verbose": False}}
    raise ValueError(f"unsupported QP solver {config.solver!r}; use 'daqp', 'qpoases' or 'osqp'")


# DAQP's exit flags (its C API), reported as text in the diagnostics
_DAQP_STATUS = {1: "optimal", 2: "soft optimal", -1: "infeasible", -2: "cycling", -3: "unbounded",
                -4: "iteration limit", -5: "nonconvex", -6: "overdetermined initial working set"}


@contextlib.contextmanager
def _quiet_stdout():
    """Silence C-level stdout (file descriptor 1) inside the block."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 1)
            yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


class MPCDCBFPlanner:
    """Turns (state, reference) into a ``Control`` by solving the MPC-DCBF QP each step."""

    def __init__(self, config: PlannerConfig | None = None) -> None:
        self.config = config or PlannerConfig()
        qp = build_qp(self.config)
        self._lbg, self._ubg, self._lbz, self._ubz, self.layout = qp.lbg, qp.ubg, qp.lbz, qp.ubz, qp.layout
        self._rollout = ca.Function("rollout", [qp.z, qp.p], [qp.states])
        self._yaw_rows, self._steer_rate_rows = self.layout.step_rows("yaw"), self.layout.step_rows("du_steer")
        self._solver = qp_solver(qp, self.config)
        self.reset()

    def reset(self) -> None:
        """Start an episode: no warm start, zero previous control."""
        self._z: np.ndarray | None = None
        self._x_plan: np.ndarray | None = None
        self._lam_g: np.ndarray | None = None
        self.last_problem: dict | None = None
        self.u_prev = np.zeros(NU)
        self._seen: dict[int, tuple[float, float]] = {}  # vehicle id → (time [s], vx [m/s]) last seen
        self._accel: dict[int, float] = {}  # vehicle id → estimated longitudinal acceleration [m/s²]

    def _observe_accelerations(self, state: TrafficState) -> None:
        """Estimate each vehicle's longitudinal acceleration from its last two observed speeds."""
        for v in state.others:
            last = self._seen.get(v.id)
            if last is not None and state.time > last[0]:
                accel = (v.vx - last[1]) / (state.time - last[0])
                self._accel[v.id] = min(max(accel, self.config.obstacle_accel_min), self.config.obstacle_accel_max)
            self._seen[v.id] = (state.time, v.vx)

    def predict_x(self, vehicle: VehicleState, times: np.ndarray) -> np.ndarray:
        """Longitudinal positions [m] at ``times`` [s]: constant acceleration, stopping at zero speed."""
        accel = self._accel.get(vehicle.id, 0.0)
        if accel < 0 and vehicle.vx > 0:
            t = np.minimum(times, vehicle.vx / -accel)
        else:
            t = times
        return vehicle.x + vehicle.vx * t + 0.5 * accel * t**2

    def _shifted(self, z: np.ndarray) -> np.ndarray:
        """The previous inputs moved one step forward in time (last input repeated)."""
        us = z[:NU * self.config.horizon].reshape(-1, NU)
        return np.concatenate([us[1:].ravel(), us[-1], z[self.layout.eps_index]])

    def _operating_point(self, x0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(x̄_k, ū_k), k = 0..N−1: the shifted previous plan, or a constant-speed roll-out."""
        n, dt = self.config.horizon, self.config.dt
        if self._z is not None:
            return np.vstack([x0, self._x_plan[2:]]), self._z[:NU * n].reshape(n, NU)
        steps = np.arange(n)[:, None] * dt
        x_bar = np.hstack([x0[0] + x0[2] * math.cos(x0[3]) * steps, np.full((n, 1), x0[1]),
                           np.full((n, 1), x0[2]), np.full((n, 1), x0[3])])
        return x_bar, np.zeros((n, NU))

    def leaders(self, state: TrafficState, ref: Reference) -> list[VehicleState]:
        """The longitudinal barriers' vehicles: the two nearest vehicles ahead occupying the ego's
        lane, then the target lane's nearest, at most ``n_leaders``. Lanes are occupied by bodies,
        not centres: a straddling vehicle occupies both lanes, and one whose lateral motion brings
        it into a lane within ``cut_in_horizon`` already counts."""
        ego, horizon = state.ego, self.config.cut_in_horizon
        lane = state.lane_of(ego.y)

        def ahead(in_lane: int) -> list[VehicleState]:
            return sorted((v for v in state.others if v.x > ego.x and in_lane in state.lanes_occupied(v, horizon)),
                          key=lambda v: (v.x, v.id))

        found = ahead(lane)[:2]
        if ref.target_lane != lane:
            found += [v for v in ahead(ref.target_lane) if v not in found][:1]
        return found[:self.config.n_leaders]

    def leader_mask(self, state: TrafficState, leader: VehicleState, x_bar: np.ndarray, ref: Reference) -> np.ndarray:
        """Per step k = 0..N−1, whether the longitudinal barrier to ``leader`` holds from x_k to x_k+1: always,
        or in the pull-out variant's lane changes, for a leader outside the target lane (one the ego leaves
        behind), only while the ego's planned body (the operating point's ȳ_k+1) is not clear of the leader's
        laterally by both half widths and r_lat: a car steering round a stopped one may pass it once beside it."""
        n, ego = self.config.horizon, state.ego
        if not (self.config.pulls_out and ref.changing) or ref.target_lane in state.lanes_occupied(
                leader, self.config.cut_in_horizon):
            return np.ones(n)
        clear = ego.half_extent_y + leader.half_extent_y + self.config.r_lat
        y_next = np.append(x_bar[1:, 1], x_bar[-1, 1])
        return (np.abs(y_next - leader.y) < clear).astype(float)

    def parameters(self, state: TrafficState, ref: Reference) -> tuple[np.ndarray, int, int]:
        """Parameter vector p for ``state``; also returns the counts of active barriers."""
        cfg, n, dt = self.config, self.config.horizon, self.config.dt
        ego = state.ego
        self._observe_accelerations(state)
        x0 = np.array([ego.x, ego.y, ego.speed, ego.heading])
        x_bar, u_bar = self._operating_point(x0)
        times = np.arange(n + 1) * dt
        ego_x_pred = np.concatenate([[ego.x], x_bar[1:, 0], [x_bar[-1, 0] + x_bar[-1, 2] * dt]])

        leader_slot, lateral_slot = self.layout.leader_slot, self.layout.lateral_slot
        leaders = np.zeros(cfg.n_leaders * leader_slot)
        chosen = self.leaders(state, ref)
        for j, leader in enumerate(chosen):
            base = j * leader_slot
            # the leader is ahead so |x − x_i| = x_i − x; its bumper-to-bumper distance
            leaders[base:base + 2] = (1.0, longitudinal_distance(ego, leader, cfg))
            leaders[base + 2:base + n + 3] = self.predict_x(leader, times)
            leaders[base + n + 3:base + 2 * n + 3] = self.leader_mask(state, leader, x_bar, ref)
            leaders[base + 2 * n + 3] = float(cfg.pulls_out and not ref.changing)

        lateral = np.zeros(cfg.n_lateral * lateral_slot)
        n_lateral = 0
        for j, other in enumerate(lateral_candidates(state, cfg)):
            base = j * lateral_slot
            xi = self.predict_x(other, times)
            mask = (np.abs(ego_x_pred - xi) <= roi_half_length(ego, other, cfg))[:n]
            lateral[base] = 1.0 if ego.y >= other.y else -1.0
            lateral[base + 1] = lateral_distance(ego, other, cfg)
            lateral[base + 2:base + n + 3] = other.y + other.vy * times
            lateral[base + n + 3:base + lateral_slot] = mask
            n_lateral += int(mask.any())
        p = np.concatenate([x0, self.u_prev, x_bar.ravel(), u_bar.ravel(), [ref.y_ref, ref.v_ref], leaders, lateral])
        return p, len(chosen), n_lateral

    # ------------------------------------------------------------ solve
    def problem(self, state: TrafficState, ref: Reference) -> tuple[dict, int, int]:
        """The QP's numeric data for ``state``: solver arguments (p, bounds, warm start) and the
        counts of active longitudinal and lateral barriers."""
        p, n_leaders, n_lateral = self.parameters(state, ref)
        z0 = self._z if self._z is not None else np.zeros(self.layout.n_z)
        speed = p[2]
        yaw_bound = max(self.config.yaw_bound(speed), abs(self.committed_yaw(speed, p[3], self.u_prev[1])))
        lbg, ubg = self._lbg.copy(), self._ubg.copy()
        lbg[self._yaw_rows], ubg[self._yaw_rows] = -yaw_bound, yaw_bound
        lbz, ubz = self._lbz, self._ubz
        steer_bound = self.config.steer_bound(speed)
        if steer_bound != self.config.steer_max:  # the pull-out variant below 20 m/s
            lbz, ubz = lbz.copy(), ubz.copy()
            lbz[self.layout.steer_columns], ubz[self.layout.steer_columns] = -steer_bound, steer_bound
            rate = self.config.steer_rate_bound(speed) * self.config.dt
            lbg[self._steer_rate_rows], ubg[self._steer_rate_rows] = -rate, rate
        return {"p": p, "x0": z0, "lbx": lbz, "ubx": ubz, "lbg": lbg, "ubg": ubg}, n_leaders, n_lateral

    def _solve(self, state: TrafficState, ref: Reference) -> _Solution:
        """Solve the QP for ``(state, ref)`` without changing the planner's warm start."""
        args, n_leaders, n_lateral = self.problem(state, ref)
        return self._call(args, n_leaders, n_lateral)

    def _with_wider_yaw(self, solution: _Solution) -> _Solution:
        """``solution``'s QP solved again with its yaw bound widened by ``yaw_retry_margin``."""
        args = solution.args
        widened = {**args, "lbg": args["lbg"].copy(), "ubg": args["ubg"].copy()}
        widened["lbg"][self._yaw_rows] -= self.config.yaw_retry_margin
        widened["ubg"][self._yaw_rows] += self.config.yaw_retry_margin
        retry = self._call(widened, solution.n_leaders, solution.n_lateral)
        retry.solve_time += solution.solve_time
        return retry

    def _call(self, args: dict, n_leaders: int, n_lateral: int) -> _Solution:
        """One call of the QP solver with the arguments ``args``."""
        warm_duals = {} if self._lam_g is None else {"lam_g0": self._lam_g}
        start = time.perf_counter()
        sol = self._solver(**args, **warm_duals)
        solve_time = time.perf_counter() - start
        stats = self._solver.stats()
        raw_status = stats.get("return_status", "unknown")
        status = _DAQP_STATUS.get(raw_status, str(raw_status)) if self.config.solver == "daqp" else str(raw_status)
        z = np.asarray(sol["x"]).ravel()
        solved = bool(stats.get("success", False)) and bool(np.all(np.isfinite(z)))
        return _Solution(args, z, np.asarray(sol["lam_g"]).ravel(), float(sol["f"]), status, solved,
                         solve_time, n_leaders, n_lateral)

    def plan(self, state: TrafficState, ref: Reference) -> Plan:
        """Solve the QP for ``state`` and return the first control with diagnostics.

        During a lane change, a plan that needs longitudinal slack (the target lane is blocked) is
        compared with a plan back to the origin lane; when that one needs less, the change is
        aborted (``diagnostics.aborted``; the caller turns its reference around). In the pull-out variant a
        step left without a solution is solved once more with the yaw bound widened by ``yaw_retry_margin``.
        """
        solution = self._solve(state, ref)
        self.last_problem = solution.args  # the QP data of this step's reference (benchmarks replay it)
        aborted = False
        if ref.changing and (not solution.solved or solution.slack_lon > self.config.abort_slack_tol):
            back = Reference(target_lane=ref.origin_lane, y_ref=state.lane_center(ref.origin_lane),
                             v_ref=ref.v_ref, origin_lane=ref.origin_lane)
            alternative = self._solve(state, back)
            if alternative.solved and (not solution.solved or
                                       alternative.slack_lon < solution.slack_lon - self.config.abort_slack_tol):
                alternative.solve_time += solution.solve_time
                solution, aborted = alternative, True
        if not solution.solved and self.config.pulls_out:
            solution = self._with_wider_yaw(solution)
        return self._commit(state, solution, aborted)

    def _commit(self, state: TrafficState, solution: _Solution, aborted: bool) -> Plan:
        """Keep ``solution`` as the warm start of the next step; the plan it gives."""
        x0 = solution.args["p"][:NX]
        if not solution.solved:
            self._z, self._lam_g = None, None
            control = self.fallback(state)
            self.u_prev = np.array([control.acceleration, control.steering])
            trajectory = np.tile(x0, (self.config.horizon + 1, 1))
            return Plan(control, PlanDiagnostics(f"fallback: {solution.status}", False, 0.0, 0.0,
                                                 solution.solve_time, math.nan, solution.n_leaders,
                                                 solution.n_lateral, trajectory, aborted))
        z = solution.z
        self._z, self._lam_g = self._shifted(z), solution.lam_g
        u0 = z[self.layout.u_index(0)]
        self.u_prev = u0.copy()
        trajectory = np.asarray(self._rollout(z, solution.args["p"]))
        self._x_plan = trajectory
        diagnostics = PlanDiagnostics(solution.status, True, solution.slack_lon, solution.slack_lat,
                                      solution.solve_time, solution.cost, solution.n_leaders, solution.n_lateral,
                                      trajectory, aborted)
        return Plan(Control(float(u0[0]), float(u0[1])), diagnostics)

    def committed_yaw(self, speed: float, yaw: float, steering: float) -> float:
        """Yaw [rad] reached if the steering returns to zero as fast as the rate limit allows.

        The yaw limit is widened to this value so that it never contradicts the steering rate
        limit (the linearisation can leave the ego slightly past the limit with steering on).
        """
        cfg = self.config
        step = cfg.steer_rate_bound(speed) * cfg.dt
        while steering * yaw >= 0 and steering != 0.0:  # steering still turns the ego further out
            steering -= math.copysign(min(step, abs(steering)), steering)  # the next control's ramp
            yaw += speed * math.sin(slip_angle(steering)) / (cfg.wheelbase / 2.0) * cfg.dt
        return yaw

    def fallback(self, state: TrafficState) -> Control:
        """Brake in lane: strong deceleration, PD steering toward the current lane centre."""
        return brake_in_lane(state, state.lane_of(state.ego.y), self.config.fallback_accel, self.config)


def brake_in_lane(state: TrafficState, lane: int, accel: float, config: PlannerConfig) -> Control:
    """Decelerate at ``accel`` [m/s²] (never into reversing) with PD steering toward ``lane``'s centre."""
    ego = state.ego
    lateral_error = ego.y - state.lane_center(lane)
    steering = -config.fallback_kp * lateral_error - config.fallback_kd * ego.heading
    accel = max(accel, -max(ego.speed, 0.0) / config.dt)
    return Control(accel, float(np.clip(steering, -config.steer_max, config.steer_max)))
