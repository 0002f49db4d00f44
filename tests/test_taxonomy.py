"""The failure taxonomy on hand-made step logs with known answers."""

from __future__ import annotations

import pytest

from larl.taxonomy import CLASSES, classify
from tests.conftest import DT, step


def contact(dx: float, dy: float, vy: float = 0.0, length: float = 5.0) -> dict:
    """The collision geometry of a 5 m × 2 m ego with a partner at (dx, dy) of ``length`` × 2 m."""
    return {"id": 7, "dx": dx, "dy": dy, "vx": 20.0, "vy": vy, "heading": 0.0, "length": length, "width": 2.0,
            "overlap_x": (5.0 + length) / 2 - abs(dx), "overlap_y": 2.0 - abs(dy)}


def track(last: dict, steps: int = 40) -> list[dict]:
    return [step(k) for k in range(steps - 1)] + [step(steps - 1, **last)]


@pytest.mark.parametrize("last,survivable,expected", [
    ({"collision": True, "collision_with": contact(4.9, 0.1)}, True, "ego rear-ends its leader"),
    ({"collision": True, "collision_with": contact(9.9, -0.3, length=15.0)}, True, "ego rear-ends its leader"),
    ({"collision": True, "collision_with": contact(-4.9, 0.0)}, True, "ego rear-ended"),
    ({"collision": True, "changing": True, "collision_with": contact(2.0, -1.9)}, True,
     "side-swipe during an ego change"),
    ({"collision": True, "collision_with": contact(3.0, -1.8, vy=1.2)}, True, "cut-in by another vehicle"),
    ({"collision": True, "collision_with": contact(1.0, 1.9)}, True, "other"),
    ({"collision": True, "collision_with": None}, True, "other"),
    ({"unsolvable": True}, True, "unsolvable"),
    ({"offroad": True}, True, "off-road"),
])
def test_each_failure_gets_its_class(last, survivable, expected):
    assert classify(track(last), survivable, DT) == expected
    assert expected in CLASSES


def test_spawn_conflict_only_on_an_unsurvivable_seed_within_the_oracle_horizon():
    early = track({"collision": True, "collision_with": contact(4.9, 0.0)}, steps=5)
    assert classify(early, False, DT) == "spawn conflict"
    assert classify(early, True, DT) == "ego rear-ends its leader"
    late = track({"collision": True, "collision_with": contact(4.9, 0.0)}, steps=100)
    assert classify(late, False, DT) == "ego rear-ends its leader"


def test_success_has_no_class_and_offroad_can_be_allowed():
    assert classify(track({}), True, DT) is None
    assert classify(track({"offroad": True}), True, DT, offroad_fails=False) is None


def test_the_stored_column_layout_is_classified_like_the_records():
    records = track({"collision": True, "collision_with": contact(-4.9, 0.0)})
    columns = {key: [r[key] for r in records] for key in records[0]}
    assert classify(columns, True, DT) == classify(records, True, DT) == "ego rear-ended"


def test_report_pairs_before_and_after_over_the_same_seeds_and_checkpoint(tmp_path):
    import pandas as pd

    from larl.report import before_after_table, taxonomy_table

    before = tmp_path / "before.csv"
    keep = {"decider": "keep", "training_reward": "", "checkpoint_sha256": ""}
    larl = {"decider": "larl", "training_reward": "larl", "checkpoint_sha256": "0123456789abcdef"}
    pd.concat([pd.DataFrame({"sim": "highway", **who, "planner_variant": "slack", "scenario": "lane-3-density-3.0",
                             "index": [0, 1, 2, 3], "success": [True, False, False, True]}) for who in (keep, larl)]
              ).to_csv(before, index=False)
    common = {"sim": "highway", "scenario": "lane-3-density-3.0", "index": [0, 1, 2], "success": [True, True, False],
              "spawn_survivable": [True, True, False], "failure_class": [None, None, "spawn conflict"],
              "reversing": False, "unsolvable_steps": 0, "success_steps": [300, 300, 3],
              "standing_time": [12.0, 9.8, 0.6]}  # track 0 went nowhere for 12 s
    now = pd.DataFrame({"method": "Lane keep + MPC", "checkpoint_sha256": "", **common})
    retrained = pd.DataFrame({"method": "LA-RL", "checkpoint_sha256": "fedcba9876543210", **common})  # another policy
    (row,) = before_after_table(pd.concat([now, retrained]), before).itertuples(index=False)
    assert row[1] == "Lane keep + MPC"  # LA-RL's tracks now come from another checkpoint: not paired
    assert (row[3], row[4], row[5], row[6]) == (3, "33.3", "66.7", "+33.3")  # track 3 is not paired
    (tax,) = taxonomy_table(now, ["lane-3-density-3.0"]).to_dict("records")
    assert tax["Failed"] == 1 and tax["spawn conflict"] == 1 and tax["Unsurvivable seeds"] == 1
    assert tax["Survivable, failed ≤ 2 s"] == 0 and tax["Succeeded, stood ≥ 10 s"] == 1
