"""Lateral decisions at a lower rate than the planner: the training wrapper, the evaluation wrapper, and
LA-RL 1 Hz trained and evaluated through them."""

from __future__ import annotations

import numpy as np
import pytest

from larl.config import (
    ACTION_KEEP,
    ACTION_LEFT,
    ACTION_RIGHT,
    SLOW_DECISION_PERIOD,
    SLOW_DOUBLE_BUDGET_TIMESTEPS,
    SLOW_LONG_HORIZON_GAMMA,
    PPOConfig,
    RewardConfig,
)
from larl.deciders import check_decider_checkpoint, decided_rows, make_decider
from larl.decision_period import DecisionPeriodEnv, LateralDwell, PeriodicDecider, add_counts
from larl.env import LARLEnv, spaces
from larl.evaluate import main as evaluate
from larl.evaluate import read_track
from larl.planner.reference import legal_actions
from larl.state import TrafficState, VehicleState, encode
from larl.train import main as train
from larl.train import parse_args, read_progress

SMALL = {"vehicles_count": 6, "duration": 2.8}  # 14 control steps: two whole decisions of five and one of four


def _change(state) -> int:
    """A lane change that stays on the road from ``state``."""
    return ACTION_LEFT if legal_actions(state)[ACTION_LEFT] else ACTION_RIGHT


def test_a_decision_is_period_control_steps_with_lane_keep_after_the_action():
    plain = LARLEnv("lane-3-density-1.0", **SMALL)
    summed = DecisionPeriodEnv(LARLEnv("lane-3-density-1.0", **SMALL), 5)
    last = DecisionPeriodEnv(LARLEnv("lane-3-density-1.0", **SMALL), 5, reward="last")
    for env in (plain, summed, last):
        env.reset(seed=4)
    action = _change(plain.state)
    for decision, steps in enumerate((5, 5, 4)):
        total, sums, moves = 0.0, {}, {}
        for step in range(steps):
            observation, reward, terminated, truncated, info = plain.step(action if step == 0 else ACTION_KEEP)
            total += reward
            add_counts(sums, info["rewards"])
            add_counts(moves, info["lateral"])
        got, got_last = summed.step(action), last.step(action)
        np.testing.assert_array_equal(got[0], observation)  # the state after the decision's last step
        assert got[1] == pytest.approx(total) and got[2:4] == (terminated, truncated)
        assert got[4]["rewards"] == pytest.approx(sums) and got[4]["time"] == pytest.approx(info["time"])
        assert got[4]["lateral"] == got_last[4]["lateral"] == moves  # counted over the steps with either reward
        np.testing.assert_array_equal(got_last[0], observation)
        # highway-env's: the reward of the state the decision led to, once
        assert got_last[1] == pytest.approx(reward) and got_last[4]["rewards"] == pytest.approx(info["rewards"])
        if decision == 0:
            assert sums["exploration"] > 0 and got[4]["changing"]  # the change started, lane keep continues it
            assert moves["started"] == 1 and moves["too_soon"] == 0 and not info["lateral"]["started"]
            assert got_last[1] != pytest.approx(got[1])
        action = ACTION_KEEP
    assert truncated and summed.env.state.time == pytest.approx(2.8)  # the last decision ended with the episode
    with pytest.raises(ValueError, match="unknown decision reward 'mean'; known: sum, last"):
        DecisionPeriodEnv(plain, 5, reward="mean")
    for env in (plain, summed, last):
        env.close()


class Recorder:
    """A decider that answers "right change" and records the episode keys it is asked about."""

    name = "recorder"

    def __init__(self) -> None:
        self.asked: list[list] = []

    def decide(self, observations, keys=None):
        self.asked.append(list(keys))
        return np.full(len(observations), ACTION_RIGHT)


def test_a_periodic_decider_asks_each_episode_every_period_th_step():
    inner = Recorder()
    decider = PeriodicDecider(inner, 3)
    observations = np.zeros((2, 4))
    answers, decided = [], []
    for keys in [["a", "b"]] * 2 + [["b", "c"]] * 3:  # "c" starts two steps later
        answers.append(decider.decide(observations, keys).tolist())
        decided.append(decided_rows(decider, 2).tolist())
    assert answers == [[2, 2], [1, 1], [1, 2], [2, 1], [1, 1]]  # b: its steps 0 and 3; c: its step 0
    assert decided == [[True, True], [False, False], [False, True], [True, False], [False, False]]
    assert decided_rows(inner, 3).tolist() == [True] * 3  # a decider without a period decides every row
    assert inner.asked == [["a", "b"], ["c"], ["b"]]  # only the episodes due
    with pytest.raises(ValueError, match="needs each row's episode key"):
        decider.decide(observations)
    with pytest.raises(ValueError, match="expected a whole number of control steps >= 1"):
        PeriodicDecider(inner, 0)


def _moves_asking_for_a_change_at_every_decision(dwell: float) -> tuple[list[float], dict]:
    """The start times [s] of a 1-Hz driver's changes that asks for one at every decision, and its lateral counts
    (high density: the planner aborts some changes, some in the step they start)."""
    env = DecisionPeriodEnv(LARLEnv("lane-3-density-3.0", duration=24.0), 5, dwell=dwell)
    env.reset(seed=1)
    starts, moves, done = [], {}, False
    while not done:
        before = env.env.state.time
        _, _, terminated, truncated, info = env.step(_change(env.env.state))
        add_counts(moves, info["lateral"])
        if info["lateral"]["started"]:
            starts.append(before)
        done = terminated or truncated
    env.close()
    return starts, moves


def test_a_dwell_holds_the_moves_the_reward_calls_too_soon():
    interval = RewardConfig.min_change_interval
    free, free_moves = _moves_asking_for_a_change_at_every_decision(0.0)
    held, held_moves = _moves_asking_for_a_change_at_every_decision(interval)
    assert free_moves["too_soon"] > 0  # without a dwell the next change starts as soon as one ends
    assert held_moves["too_soon"] == 0 and held_moves["started"] >= 2 and held_moves["planner_aborted"] > 0
    assert all(b - a >= interval for a, b in zip(held, held[1:], strict=False))  # decisions: whole seconds apart
    assert len(held) < len(free)


def _observation(time: float, target_lane: int) -> np.ndarray:
    ego = VehicleState(0.0, 4.0 * target_lane, 25.0, 0.0, 0.0, target_lane)
    return encode(TrafficState(ego, (), 3, 4.0, time, target_lane), 2)


def test_a_periodic_decider_holds_each_episode_s_moves_for_the_dwell():
    decider = PeriodicDecider(Recorder(), 5, dwell=8.0)  # always "right change"
    answers = []
    for step in range(105):  # the ego's target lane: 2 from 0.2 s (asked at step 0), 1 again from 12.0 s (an abort)
        time = step * 0.2
        target = 1 if step == 0 else 2 if time < 12.0 else 1
        answers.append(int(decider.decide(_observation(time, target)[None], ["a"])[0]))
    # asked at the decisions (every fifth step) from 8 s after each move: the request at step 0 (its step ends at
    # 0.2 s; step 40's would end exactly 8 s after it: held too), the request at step 45 (whatever the planner made
    # of it: here nothing) and the abort seen at 12.0 s
    assert [step for step, answer in enumerate(answers) if answer == ACTION_RIGHT] == [0, 45, 100]
    dwell = LateralDwell(8.0)
    dwell.observe(_observation(0.0, 1), first=True)
    assert dwell.hold(ACTION_LEFT) == ACTION_LEFT  # no move yet
    dwell.observe(_observation(0.2, 0))
    dwell.observe(_observation(8.0, 0))
    assert dwell.hold(ACTION_RIGHT) == ACTION_KEEP  # would start 8.0 s after the move seen at 0.2 s: too soon
    dwell.observe(_observation(8.2, 0))
    assert dwell.hold(ACTION_RIGHT) == ACTION_RIGHT  # 8.2 s after it
    with pytest.raises(ValueError, match="finite number of seconds >= 0"):
        LateralDwell(-1.0)


@pytest.mark.parametrize("argv,message", [
    (["--dwell", "-1"], "dwell -1.0: expected a finite number of seconds >= 0"),
    (["--algo", "dqn-mlp", "--dwell", "8"], "--dwell does not apply to dqn-mlp"),
    (["--decision-period", "0"], "--decision-period must be >= 1"),
    (["--algo", "dqn-mlp", "--decision-period", "5"], "--decision-period does not apply to dqn-mlp"),
    (["--method", "larl-1hz", "--decision-period", "2"], "--decision-period 2 contradicts --method larl-1hz"),
    (["--method", "larl-1hz-16k", "--timesteps", "8000"], "--timesteps 8000 contradicts --method larl-1hz-16k"),
])
def test_bad_decision_periods_are_one_error_line(argv, message, capsys):
    with pytest.raises(SystemExit):
        parse_args(argv)
    assert message in capsys.readouterr().err


def test_the_decision_reward_is_each_algorithm_s_unless_asked(capsys):
    assert parse_args([]).decision_reward == "sum"
    assert parse_args(["--algo", "dqn-mlp"]).decision_reward == "last"  # highway-env's, as its scripts train on
    assert parse_args(["--algo", "dqn-mlp", "--decision-reward", "sum"]).decision_reward == "sum"
    with pytest.raises(SystemExit):
        parse_args(["--decision-reward", "mean"])
    assert "unknown --decision-reward 'mean'; known: sum, last" in capsys.readouterr().err


def test_larl_1hz_trains_on_decisions_and_drives_with_them(tmp_path):
    args = parse_args(["--method", "larl-1hz"])
    assert (args.decision_period, args.gamma, args.legal_only, args.commit_changes, args.prompt) == \
        (SLOW_DECISION_PERIOD, PPOConfig.gamma, True, True, "informed")
    assert parse_args(["--method", "larl-1hz-16k"]).timesteps == SLOW_DOUBLE_BUDGET_TIMESTEPS
    assert (args.dwell, parse_args(["--method", "larl-1hz-dwell"]).dwell) == (0.0, RewardConfig.min_change_interval)
    out = tmp_path / "run"
    train(["--method", "larl-1hz", "--scenario", "lane-3-density-1.0", "--vehicles-count", "4", "--duration", "4",
           "--timesteps", "8", "--n-steps", "8", "--n-epochs", "1", "--dtype", "float32", "--out", str(out)])
    checkpoint = out / "checkpoints" / "last.pt"
    assert read_progress(out)["rollout/ep_len_mean"].tolist() == [4.0]  # 4-s episodes of four 1-s decisions
    assert "**8** decisions of 5 control steps (40 control steps)" in (out / "summary.md").read_text()
    decider = make_decider("larl-1hz", *spaces(), checkpoint)
    assert isinstance(decider, PeriodicDecider) and (decider.period, decider.dwell) == (SLOW_DECISION_PERIOD, 0.0)
    with pytest.raises(ValueError, match="was trained with gamma = 0.8; the larl-commit decider"):
        check_decider_checkpoint("larl-commit", checkpoint)
    with pytest.raises(ValueError, match=f"0.8; the larl-1hz-long decider .* gamma = {SLOW_LONG_HORIZON_GAMMA}"):
        check_decider_checkpoint("larl-1hz-long", checkpoint)  # the 10-s horizon is another configuration
    with pytest.raises(ValueError, match=f"timesteps = 8; the larl-1hz-16k .* = {SLOW_DOUBLE_BUDGET_TIMESTEPS}"):
        check_decider_checkpoint("larl-1hz-16k", checkpoint)  # so is twice the budget
    with pytest.raises(ValueError, match="dwell = 0.0; the larl-1hz-dwell decider"):
        check_decider_checkpoint("larl-1hz-dwell", checkpoint)  # and a dwell
    evaluate(["--decider", "larl-1hz", "--checkpoint", str(checkpoint), "--scenario", "lane-3-density-1.0",
              "--tracks", "1", "--duration", "2", "--out", str(tmp_path / "eval")])
    (path,) = (tmp_path / "eval").glob("tracks/*/*.json.gz")
    track = read_track(path)
    actions = track["steps"]["action"]
    assert len(actions) == 10 or track["metrics"]["collision"]
    assert all(action == ACTION_KEEP for step, action in enumerate(actions) if step % SLOW_DECISION_PERIOD)
    decided = track["steps"]["decided"]
    assert decided == [step % SLOW_DECISION_PERIOD == 0 for step in range(len(actions))]
    decisions = [action for action, was in zip(actions, decided, strict=True) if was]
    assert track["metrics"]["keep_share"] == pytest.approx(decisions.count(ACTION_KEEP) / len(decisions))
    times = track["steps"]["decision_time"]
    assert all(t > 0 for t, was in zip(times, decided, strict=True) if was) and not any(
        t for t, was in zip(times, decided, strict=True) if not was)
    assert track["metrics"]["control_efficiency"] == pytest.approx(np.mean([t for t in times if t > 0]))


def test_larl_1hz_dwell_drives_with_the_dwell_it_trained_with(tmp_path):
    out = tmp_path / "run"
    train(["--method", "larl-1hz-dwell", "--scenario", "lane-3-density-1.0", "--vehicles-count", "4", "--duration",
           "2", "--timesteps", "4", "--n-steps", "4", "--n-epochs", "1", "--dtype", "float32", "--out", str(out)])
    checkpoint = out / "checkpoints" / "last.pt"
    decider = make_decider("larl-1hz-dwell", *spaces(), checkpoint)
    assert (decider.period, decider.dwell) == (SLOW_DECISION_PERIOD, RewardConfig.min_change_interval)
    with pytest.raises(ValueError, match="dwell = 8.0; the larl-1hz decider is defined with dwell = 0.0"):
        check_decider_checkpoint("larl-1hz", checkpoint)  # LA-RL 1 Hz is defined without one
    assert parse_args(["--method", "larl-1hz-dwell-pull-out"]).planner == "pull-out"
    with pytest.raises(ValueError, match="planner = slack; the larl-1hz-dwell-pull-out decider .* = pull-out"):
        check_decider_checkpoint("larl-1hz-dwell-pull-out", checkpoint)  # trained on the paper's planner
