"""The paper's reported numbers, quoted (not reproduced), in one place: the report sets them beside ours.

- :data:`TABLE_RESULTS`: Table II (three-lane densities) and Table III (challenging settings: LA-RL and its
  ablations), per method and scenario: S.R. [%], Avg. Jerk [m/s³] and Avg. L.C. (the mean of "round (mean)").
  Methods are named as larl's registry does (:data:`larl.deciders.REGISTRY`), with the ablation's tag
  (``larl.report.method_label``).
- :data:`OTHER_SUCCESS`: success rates of methods larl does not run (Fig. sr_group_2 and the text).
- :data:`OTHER_EFFICIENCY`: Table V's rows of methods larl does not run.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PaperRow:
    success_rate: float  # S.R. [%]
    jerk: float  # Avg. Jerk [m/s³]
    lane_changes: float  # Avg. L.C. per track (the mean in "round (mean)")


LOW, MEDIUM, HIGH = "lane-3-density-1.0", "lane-3-density-2.0", "lane-3-density-3.0"
L4_D2, L5_D25, L5_D3 = "lane-4-density-2.0", "lane-5-density-2.5", "lane-5-density-3.0"

# Table II then Table III, in the paper's order: (decider, ablation tag or None, scenario, S.R. [%], jerk, L.C.)
_ROWS = (
    ("dqn-mlp", None, LOW, 67.0, 4.3606, 1.78), ("dqn-mlp", None, MEDIUM, 24.0, 9.0048, 3.72),
    ("dqn-mlp", None, HIGH, 7.0, 18.4072, 0.91),
    ("dqn-cnn", None, LOW, 4.0, 11.1705, 2.55), ("dqn-cnn", None, MEDIUM, 0.0, 20.5517, 1.33),
    ("dqn-cnn", None, HIGH, 0.0, 38.2798, 0.77),
    ("ppo-mlp", None, LOW, 60.0, 2.6733, 0.44), ("ppo-mlp", None, MEDIUM, 12.0, 11.6740, 0.20),
    ("ppo-mlp", None, HIGH, 5.0, 23.9956, 0.04),
    ("ppo-attention", None, LOW, 94.0, 0.0614, 0.06), ("ppo-attention", None, MEDIUM, 22.0, 2.2938, 0.26),
    ("ppo-attention", None, HIGH, 2.0, 4.2211, 0.12),
    ("so-dm", None, LOW, 32.0, 1.4525, 0.58), ("so-dm", None, MEDIUM, 3.0, 4.1397, 0.08),
    ("so-dm", None, HIGH, 0.0, 3.5187, 0.00),
    ("drb-fsm", None, LOW, 29.0, 1.4529, 0.57), ("drb-fsm", None, MEDIUM, 10.0, 3.0203, 0.14),
    ("drb-fsm", None, HIGH, 2.0, 2.5215, 0.01),
    ("larl", None, LOW, 100.0, 0.3258, 3.87), ("larl", None, MEDIUM, 98.0, 0.0142, 3.80),
    ("larl", None, HIGH, 84.0, 0.7000, 2.65), ("larl", None, L4_D2, 97.5, 0.9548, 3.33),
    ("larl", None, L5_D25, 92.5, 1.0979, 9.20), ("larl", None, L5_D3, 80.0, 1.3905, 8.28),
    ("larl", "simple reward", L4_D2, 92.5, 0.9634, 2.025), ("larl", "simple reward", L5_D25, 85.0, 1.3202, 12.58),
    ("larl", "simple reward", L5_D3, 80.0, 2.0069, 12.45),
    ("larl", "less-slack", L4_D2, 90.0, 1.0609, 3.15), ("larl", "less-slack", L5_D25, 87.5, 1.1694, 5.93),
    ("larl", "less-slack", L5_D3, 77.5, 1.0910, 6.85),
)


def _by_method(rows) -> dict[tuple[str, str | None], dict[str, PaperRow]]:
    table: dict[tuple[str, str | None], dict[str, PaperRow]] = {}
    for decider, tag, scenario, *values in rows:
        table.setdefault((decider, tag), {})[scenario] = PaperRow(*values)
    return table


TABLE_RESULTS = _by_method(_ROWS)  # (decider, ablation tag or None) -> scenario -> PaperRow

OTHER_SUCCESS = {  # method -> {scenario: success rate [%]}
    "Hybrid-Driving (paper)": {L4_D2: 80.0, L5_D25: 72.5, L5_D3: 45.0},
    "DiLu (paper)": {L4_D2: 70.0, L5_D3: 35.0},
    "GRAD (paper)": {L5_D3: 10.0},
}
OTHER_EFFICIENCY = {  # (method, scenario) -> (avg driving time [s], control efficiency [s/decision])
    ("DiLu (paper)", L4_D2): (23.00, 14.33), ("ADRD (paper)", L4_D2): (25.15, 1e-6),
    ("DiLu (paper)", L5_D25): (16.00, 12.42), ("ADRD (paper)", L5_D25): (16.75, 1e-6),
    ("DiLu (paper)", L5_D3): (10.10, 12.67), ("ADRD (paper)", L5_D3): (13.55, 1e-6),
}
